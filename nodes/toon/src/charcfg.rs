//! The rest skeleton of a drawn character, from the `char_cfg.yaml` layout of the
//! AnimatedDrawings characters (`skeleton:` a list of `- loc: [x, y]`, `name:`, `parent:`).
//! Only that subset of YAML is read; anything else under `skeleton:` is an error.

use crate::ToonError;

/// One joint of a drawn rest skeleton, in pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct DrawnJoint {
    pub name: String,
    pub parent: Option<String>,
    pub loc: [f64; 2],
}

fn err(src: &str, line: usize, detail: impl Into<String>) -> ToonError {
    ToonError::Text {
        source_name: src.into(),
        line,
        col: 1,
        detail: detail.into(),
    }
}

/// Reads the `skeleton:` list of a `char_cfg.yaml`; `src` names the file in errors.
pub fn read_skeleton(src: &str, text: &str) -> Result<Vec<DrawnJoint>, ToonError> {
    let mut out: Vec<DrawnJoint> = Vec::new();
    let mut in_skel = false;
    let (mut loc, mut name, mut parent): (Vec<f64>, Option<String>, Option<Option<String>>) =
        (vec![], None, None);
    let mut start = 0;
    let flush = |loc: &mut Vec<f64>,
                 name: &mut Option<String>,
                 parent: &mut Option<Option<String>>,
                 line: usize,
                 out: &mut Vec<DrawnJoint>|
     -> Result<(), ToonError> {
        if loc.is_empty() && name.is_none() && parent.is_none() {
            return Ok(());
        }
        let n = name
            .take()
            .ok_or_else(|| err(src, line, "a skeleton entry has no `name:`"))?;
        let p = parent
            .take()
            .ok_or_else(|| err(src, line, format!("joint `{n}` has no `parent:`")))?;
        if loc.len() != 2 {
            return Err(err(
                src,
                line,
                format!(
                    "joint `{n}` needs `loc:` with two numbers, found {}",
                    loc.len()
                ),
            ));
        }
        out.push(DrawnJoint {
            name: n,
            parent: p,
            loc: [loc[0], loc[1]],
        });
        loc.clear();
        Ok(())
    };
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let t = raw.trim();
        if !raw.starts_with(' ') && !raw.starts_with('-') && !t.is_empty() {
            if in_skel {
                flush(&mut loc, &mut name, &mut parent, start, &mut out)?;
            }
            in_skel = t == "skeleton:";
            continue;
        }
        if !in_skel || t.is_empty() {
            continue;
        }
        let body = if let Some(rest) = raw.strip_prefix("- ") {
            flush(&mut loc, &mut name, &mut parent, start, &mut out)?;
            start = line;
            rest.trim()
        } else {
            t
        };
        if let Some(v) = body.strip_prefix("- ") {
            loc.push(
                v.trim()
                    .parse()
                    .map_err(|_| err(src, line, format!("`{}` is not a number", v.trim())))?,
            );
        } else if body == "loc:" {
            loc.clear();
        } else if let Some(v) = body.strip_prefix("name:") {
            name = Some(v.trim().to_string());
        } else if let Some(v) = body.strip_prefix("parent:") {
            let v = v.trim();
            parent = Some(if v == "null" || v == "~" {
                None
            } else {
                Some(v.to_string())
            });
        } else {
            return Err(err(
                src,
                line,
                format!("unexpected `{body}` in the skeleton list"),
            ));
        }
    }
    if in_skel {
        let last = text.lines().count();
        flush(&mut loc, &mut name, &mut parent, last, &mut out)?;
    }
    if out.is_empty() {
        return Err(err(src, 1, "no `skeleton:` list"));
    }
    for j in &out {
        if let Some(p) = &j.parent {
            if !out.iter().any(|k| &k.name == p) {
                return Err(err(
                    src,
                    1,
                    format!(
                        "joint `{}` names parent `{p}`, which is not in the skeleton",
                        j.name
                    ),
                ));
            }
        }
    }
    Ok(out)
}
