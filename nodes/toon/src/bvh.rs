//! A BVH (Biovision hierarchy) parser: the skeleton hierarchy, channels, frame time and
//! frames, with `line:col` errors. ToonSynth (thesis ch. 6, §3) takes its source and
//! target skeletal animations S_o and T_o from motion capture; the CMU database is BVH.
//!
//! Conventions: the rotation channels of a joint, in the order listed, compose its local
//! rotation `R = R_c1 · R_c2 · R_c3` (column vectors); a joint's local transform is the
//! translation `offset + position channels` followed by `R`. An `End Site` becomes a leaf
//! joint named `<parent>_end` with no channels.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::ToonError;

/// One degree of freedom of a joint, as the BVH `CHANNELS` line names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Channel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl Channel {
    fn parse(word: &str) -> Option<Channel> {
        Some(match word.to_ascii_lowercase().as_str() {
            "xposition" => Channel::Xposition,
            "yposition" => Channel::Yposition,
            "zposition" => Channel::Zposition,
            "xrotation" => Channel::Xrotation,
            "yrotation" => Channel::Yrotation,
            "zrotation" => Channel::Zrotation,
            _ => return None,
        })
    }
}

/// One joint of the hierarchy (parents come before their children).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    pub name: String,
    pub parent: Option<usize>,
    pub offset: DVec3,
    pub channels: Vec<Channel>,
    /// An `End Site` (a leaf with no channels).
    pub end_site: bool,
}

/// A parsed BVH file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bvh {
    pub joints: Vec<Joint>,
    /// Seconds per frame.
    pub frame_time: f64,
    /// Per frame, every joint's channel values in hierarchy order (degrees, units).
    pub frames: Vec<Vec<f64>>,
}

impl Bvh {
    /// Channel values per frame.
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }
    /// Index of the first channel of each joint within a frame's values.
    pub fn channel_starts(&self) -> Vec<usize> {
        let mut at = 0;
        self.joints
            .iter()
            .map(|j| {
                let s = at;
                at += j.channels.len();
                s
            })
            .collect()
    }
    /// The joint called `name`.
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }
    /// Frames per second.
    pub fn fps(&self) -> f64 {
        1.0 / self.frame_time
    }
}

/// Limits that keep a malformed or hostile file from exhausting memory.
#[derive(Debug, Clone, Copy)]
pub struct BvhLimits {
    pub max_joints: usize,
    pub max_values: usize,
}

impl Default for BvhLimits {
    fn default() -> Self {
        BvhLimits {
            max_joints: 1024,
            max_values: 64 << 20,
        }
    }
}

/// A word of the hierarchy with its 1-based position.
#[derive(Debug, Clone)]
struct Tok<'a> {
    text: &'a str,
    line: usize,
    col: usize,
}

/// Words of `text` (braces are words of their own), with positions.
fn tokens(text: &str) -> Vec<Tok<'_>> {
    let mut out = Vec::new();
    for (li, line) in text.lines().enumerate() {
        let mut start = None;
        for (ci, ch) in line.char_indices() {
            let brace = ch == '{' || ch == '}';
            if ch.is_whitespace() || brace {
                if let Some(s) = start.take() {
                    out.push(Tok {
                        text: &line[s..ci],
                        line: li + 1,
                        col: s + 1,
                    });
                }
                if brace {
                    out.push(Tok {
                        text: &line[ci..ci + 1],
                        line: li + 1,
                        col: ci + 1,
                    });
                }
            } else if start.is_none() {
                start = Some(ci);
            }
        }
        if let Some(s) = start {
            out.push(Tok {
                text: &line[s..],
                line: li + 1,
                col: s + 1,
            });
        }
    }
    out
}

/// The parser's cursor over the hierarchy's words.
struct Cursor<'a> {
    toks: Vec<Tok<'a>>,
    at: usize,
    name: &'a str,
    /// Where the text ends, for "unexpected end" errors.
    end: (usize, usize),
}

impl<'a> Cursor<'a> {
    fn err_at(&self, line: usize, col: usize, detail: impl Into<String>) -> ToonError {
        ToonError::Bvh {
            source_name: self.name.to_string(),
            line,
            col,
            detail: detail.into(),
        }
    }
    fn err(&self, detail: impl Into<String>) -> ToonError {
        let (l, c) = self.toks.get(self.at).map_or(self.end, |t| (t.line, t.col));
        self.err_at(l, c, detail)
    }
    fn next(&mut self, what: &str) -> Result<Tok<'a>, ToonError> {
        let t = self
            .toks
            .get(self.at)
            .cloned()
            .ok_or_else(|| self.err(format!("unexpected end of file, expected {what}")))?;
        self.at += 1;
        Ok(t)
    }
    fn expect(&mut self, word: &str) -> Result<Tok<'a>, ToonError> {
        let t = self.next(&format!("`{word}`"))?;
        if !t.text.eq_ignore_ascii_case(word) {
            return Err(self.err_at(
                t.line,
                t.col,
                format!("expected `{word}`, found `{}`", t.text),
            ));
        }
        Ok(t)
    }
    fn number(&mut self, what: &str) -> Result<f64, ToonError> {
        let t = self.next(what)?;
        match t.text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.err_at(
                t.line,
                t.col,
                format!("expected {what}, found `{}`", t.text),
            )),
        }
    }
    fn peek(&self) -> Option<&str> {
        self.toks.get(self.at).map(|t| t.text)
    }
}

/// Parses BVH `text`; `name` (the file) prefixes every error.
pub fn parse(name: &str, text: &str, limits: BvhLimits) -> Result<Bvh, ToonError> {
    let (head, motion_line) = split_motion(text);
    let last = head.lines().count().max(1);
    let mut c = Cursor {
        toks: tokens(head),
        at: 0,
        name,
        end: (last, 1),
    };
    c.expect("HIERARCHY")?;
    c.expect("ROOT")?;
    let mut joints = Vec::new();
    joint_body(&mut c, &mut joints, None, limits)?;
    if let Some(w) = c.peek() {
        return Err(c.err(format!(
            "expected `MOTION` after the root joint, found `{w}`"
        )));
    }
    let Some(motion_line) = motion_line else {
        return Err(c.err_at(last, 1, "the file has no MOTION section"));
    };
    let (frame_time, frames) = motion(name, text, motion_line, &joints, limits)?;
    Ok(Bvh {
        joints,
        frame_time,
        frames,
    })
}

/// The hierarchy's text, and the 0-based line index where `MOTION` stands.
fn split_motion(text: &str) -> (&str, Option<usize>) {
    let mut offset = 0;
    for (i, line) in text.split_inclusive('\n').enumerate() {
        if line.trim().eq_ignore_ascii_case("MOTION") {
            return (&text[..offset], Some(i));
        }
        offset += line.len();
    }
    (text, None)
}

/// `NAME { OFFSET .. CHANNELS .. (JOINT ..| End Site ..)* }` after `ROOT`/`JOINT`.
fn joint_body(
    c: &mut Cursor<'_>,
    joints: &mut Vec<Joint>,
    parent: Option<usize>,
    limits: BvhLimits,
) -> Result<(), ToonError> {
    let name = c.next("a joint name")?;
    if name.text == "{" {
        return Err(c.err_at(name.line, name.col, "the joint has no name"));
    }
    if joints.iter().any(|j: &Joint| j.name == name.text) {
        return Err(c.err_at(
            name.line,
            name.col,
            format!("joint `{}` is declared twice", name.text),
        ));
    }
    if joints.len() >= limits.max_joints {
        return Err(c.err_at(
            name.line,
            name.col,
            format!("more than {} joints", limits.max_joints),
        ));
    }
    c.expect("{")?;
    c.expect("OFFSET")?;
    let offset = vec3(c)?;
    c.expect("CHANNELS")?;
    let n = c.next("a channel count")?;
    let n_ch: usize = n.text.parse().ok().filter(|&k| k <= 6).ok_or_else(|| {
        c.err_at(
            n.line,
            n.col,
            format!("expected a channel count 0..=6, found `{}`", n.text),
        )
    })?;
    let mut channels = Vec::with_capacity(n_ch);
    for _ in 0..n_ch {
        let t = c.next("a channel name")?;
        let ch = Channel::parse(t.text)
            .ok_or_else(|| c.err_at(t.line, t.col, format!("unknown channel `{}`", t.text)))?;
        channels.push(ch);
    }
    let me = joints.len();
    joints.push(Joint {
        name: name.text.to_string(),
        parent,
        offset,
        channels,
        end_site: false,
    });
    children(c, joints, me, limits)
}

/// The children of joint `me`, up to and including its closing brace.
fn children(
    c: &mut Cursor<'_>,
    joints: &mut Vec<Joint>,
    me: usize,
    limits: BvhLimits,
) -> Result<(), ToonError> {
    loop {
        let t = c.next("`JOINT`, `End Site` or `}`")?;
        match t.text {
            "}" => return Ok(()),
            w if w.eq_ignore_ascii_case("JOINT") => joint_body(c, joints, Some(me), limits)?,
            w if w.eq_ignore_ascii_case("End") => {
                c.expect("Site")?;
                c.expect("{")?;
                c.expect("OFFSET")?;
                let offset = vec3(c)?;
                c.expect("}")?;
                let name = format!("{}_end", joints[me].name);
                joints.push(Joint {
                    name,
                    parent: Some(me),
                    offset,
                    channels: vec![],
                    end_site: true,
                });
            }
            w => {
                return Err(c.err_at(
                    t.line,
                    t.col,
                    format!("expected `JOINT`, `End Site` or `}}`, found `{w}`"),
                ))
            }
        }
    }
}

fn vec3(c: &mut Cursor<'_>) -> Result<DVec3, ToonError> {
    Ok(DVec3::new(
        c.number("a number")?,
        c.number("a number")?,
        c.number("a number")?,
    ))
}

/// The MOTION section, starting at 0-based line `at`: frame count, frame time, frames.
fn motion(
    name: &str,
    text: &str,
    at: usize,
    joints: &[Joint],
    limits: BvhLimits,
) -> Result<(f64, Vec<Vec<f64>>), ToonError> {
    let err = |line: usize, col: usize, d: String| ToonError::Bvh {
        source_name: name.to_string(),
        line: line + 1,
        col,
        detail: d,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .skip(at + 1)
        .filter(|(_, l)| !l.trim().is_empty());
    let header = |lines: &mut dyn Iterator<Item = (usize, &str)>,
                  key: &str|
     -> Result<(usize, f64), ToonError> {
        let (i, l) = lines
            .next()
            .ok_or_else(|| err(at, 1, format!("MOTION has no `{key}` line")))?;
        let rest = l.trim_start();
        let col = l.len() - rest.len() + 1;
        let Some(v) = rest.strip_prefix(key) else {
            return Err(err(
                i,
                col,
                format!("expected `{key}`, found `{}`", rest.trim()),
            ));
        };
        let v = v.trim();
        let x = v.parse::<f64>().ok().filter(|x| x.is_finite() && *x >= 0.0);
        x.map(|x| (i, x)).ok_or_else(|| {
            err(
                i,
                col + key.len(),
                format!("`{key}` needs a non-negative number, found `{v}`"),
            )
        })
    };
    let (fi, count) = header(&mut lines, "Frames:")?;
    let (ti, frame_time) = header(&mut lines, "Frame Time:")?;
    if count.fract() != 0.0 {
        return Err(err(
            fi,
            1,
            format!("`Frames:` must be a whole number, found {count}"),
        ));
    }
    if frame_time <= 0.0 {
        return Err(err(ti, 1, "`Frame Time:` must be positive".into()));
    }
    let n_ch: usize = joints.iter().map(|j| j.channels.len()).sum();
    let count = count as usize;
    if count.saturating_mul(n_ch.max(1)) > limits.max_values {
        return Err(err(
            fi,
            1,
            format!(
                "{count} frames of {n_ch} channels exceed the limit of {} values",
                limits.max_values
            ),
        ));
    }
    let mut frames = Vec::with_capacity(count);
    for (i, l) in lines {
        let mut row = Vec::with_capacity(n_ch);
        for (k, w) in l.split_whitespace().enumerate() {
            let v = w.parse::<f64>().ok().filter(|v| v.is_finite());
            let col = w.as_ptr() as usize - l.as_ptr() as usize + 1;
            row.push(v.ok_or_else(|| {
                err(
                    i,
                    col,
                    format!(
                        "frame {}: value {} is `{w}`, not a number",
                        frames.len(),
                        k + 1
                    ),
                )
            })?);
        }
        if row.len() != n_ch {
            return Err(err(
                i,
                1,
                format!(
                    "frame {} has {} values, the hierarchy has {n_ch} channels",
                    frames.len(),
                    row.len()
                ),
            ));
        }
        if frames.len() == count {
            return Err(err(
                i,
                1,
                format!("more frames than `Frames: {count}` declares"),
            ));
        }
        frames.push(row);
    }
    if frames.len() != count {
        let last = text.lines().count();
        return Err(err(
            last.saturating_sub(1),
            1,
            format!(
                "`Frames: {count}` declared, the file holds {}",
                frames.len()
            ),
        ));
    }
    Ok((frame_time, frames))
}
