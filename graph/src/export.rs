//! Writing named outputs under `--out DIR/<name>/`, atomically per output.

use std::fs;
use std::path::{Path, PathBuf};

use image::{ImageBuffer, Luma, LumaA, Rgb, Rgba};
use thiserror::Error;

use crate::registry::Registry;
use crate::value::{Image, Pixels, Value};

/// Export failures, naming the output and path.
#[derive(Debug, Error)]
pub enum ExportError {
    #[error("output `{name}`: cannot write {path}: {message}")]
    Io {
        name: String,
        path: String,
        message: String,
    },
    #[error("output `{name}`: {message}")]
    Unsafe { name: String, message: String },
}

/// Write an image as PNG: u16 stays 16-bit, u8 and f32 become 8-bit.
/// Images with more than 4 channels write their first 4.
pub fn write_png(img: &Image, path: &Path) -> Result<(), String> {
    let (w, h) = (img.width, img.height);
    let c = img.channels as usize;
    let res = match (&img.data, c) {
        (Pixels::U16(d), 1) => {
            ImageBuffer::<Luma<u16>, _>::from_raw(w, h, d.clone()).map(|b| b.save(path))
        }
        (Pixels::U16(d), 3) => {
            ImageBuffer::<Rgb<u16>, _>::from_raw(w, h, d.clone()).map(|b| b.save(path))
        }
        (Pixels::U16(d), 4) => {
            ImageBuffer::<Rgba<u16>, _>::from_raw(w, h, d.clone()).map(|b| b.save(path))
        }
        _ => {
            let v = img.to_u8();
            match c {
                1 => ImageBuffer::<Luma<u8>, _>::from_raw(w, h, v).map(|b| b.save(path)),
                2 => ImageBuffer::<LumaA<u8>, _>::from_raw(w, h, v).map(|b| b.save(path)),
                3 => ImageBuffer::<Rgb<u8>, _>::from_raw(w, h, v).map(|b| b.save(path)),
                _ => {
                    let rgba: Vec<u8> = v
                        .chunks_exact(c)
                        .flat_map(|p| [p[0], p[1], p[2], p[3]])
                        .collect();
                    ImageBuffer::<Rgba<u8>, _>::from_raw(w, h, rgba).map(|b| b.save(path))
                }
            }
        }
    };
    match res {
        Some(Ok(())) => Ok(()),
        Some(Err(e)) => Err(e.to_string()),
        None => Err("image buffer has the wrong size".into()),
    }
}

/// Write `value` into `out/<name>/`, replacing what was there only once the new
/// folder is complete. Returns the files written (final paths).
pub fn export(
    reg: &Registry,
    value: &Value,
    out: &Path,
    name: &str,
    allow_outside: bool,
) -> Result<Vec<PathBuf>, ExportError> {
    let io = |p: &Path, e: String| ExportError::Io {
        name: name.to_string(),
        path: p.display().to_string(),
        message: e,
    };
    // Validation already refuses such names in documents; this also covers
    // names made at run time (e.g. `--target` outputs named after node ids).
    if !crate::validate::safe_output_name(name) {
        return Err(ExportError::Unsafe {
            name: name.to_string(),
            message: format!(
                "not a plain folder name: output names {}",
                crate::doc::names::GRAMMAR
            ),
        });
    }
    fs::create_dir_all(out).map_err(|e| io(out, e.to_string()))?;
    let dest = out.join(name);
    if !allow_outside {
        check_inside(out, &dest).map_err(|m| ExportError::Unsafe {
            name: name.to_string(),
            message: m,
        })?;
    }
    let tmp = out.join(format!(".{name}.tmp-{}", std::process::id()));
    let _ = fs::remove_dir_all(&tmp);
    fs::create_dir_all(&tmp).map_err(|e| io(&tmp, e.to_string()))?;
    let mut files = Vec::new();
    let r = write_value(reg, value, &tmp, name, &mut files);
    if let Err(e) = r {
        let _ = fs::remove_dir_all(&tmp);
        return Err(io(&tmp, e));
    }
    if dest.symlink_metadata().is_ok() {
        let old = out.join(format!(".{name}.old-{}", std::process::id()));
        fs::rename(&dest, &old).map_err(|e| io(&dest, e.to_string()))?;
        let _ = fs::remove_dir_all(&old).or_else(|_| fs::remove_file(&old));
    }
    fs::rename(&tmp, &dest).map_err(|e| io(&dest, e.to_string()))?;
    Ok(files
        .into_iter()
        .map(|f| dest.join(f.strip_prefix(&tmp).unwrap_or(&f)))
        .collect())
}

/// `dest` must stay inside `out` even through symlinks.
pub fn check_inside(out: &Path, dest: &Path) -> Result<(), String> {
    let base = fs::canonicalize(out).map_err(|e| format!("{}: {e}", out.display()))?;
    if let Ok(meta) = dest.symlink_metadata() {
        if meta.file_type().is_symlink() {
            let target = fs::canonicalize(dest).unwrap_or_else(|_| dest.to_path_buf());
            if !target.starts_with(&base) {
                return Err(format!("{} is a symlink leading outside --out ({}); pass --allow-outside-out to permit it", dest.display(), target.display()));
            }
        }
    }
    Ok(())
}

fn write_value(
    reg: &Registry,
    value: &Value,
    dir: &Path,
    name: &str,
    files: &mut Vec<PathBuf>,
) -> Result<(), String> {
    match value {
        Value::Image(img) => {
            let p = dir.join(format!("{name}.png"));
            write_png(img, &p)?;
            files.push(p);
        }
        Value::Frames(seq) => {
            let mut r = seq.reader();
            for i in 0..seq.len {
                let f = r.frame(i).map_err(|e| e.to_string())?;
                let p = dir.join(format!("frame_{i:05}.png"));
                write_png(&f, &p)?;
                files.push(p);
            }
        }
        Value::Mesh(m) => {
            let p = dir.join(format!("{name}.obj"));
            fs::write(&p, m.to_obj()).map_err(|e| e.to_string())?;
            files.push(p);
            let prev = crate::preview::render_mesh_preview(m, 512);
            let pp = dir.join(format!("{name}_preview.png"));
            write_png(&prev, &pp)?;
            files.push(pp);
        }
        Value::Scalar(x) => {
            let p = dir.join(format!("{name}.json"));
            fs::write(
                &p,
                serde_json::to_string_pretty(&serde_json::json!({ "value": x })).unwrap(),
            )
            .map_err(|e| e.to_string())?;
            files.push(p);
        }
        Value::Table(t) => {
            let p = dir.join(format!("{name}.json"));
            fs::write(&p, serde_json::to_string_pretty(&**t).unwrap())
                .map_err(|e| e.to_string())?;
            files.push(p);
        }
        Value::File(f) => {
            let ext: String = f
                .ext
                .chars()
                .filter(|c| c.is_ascii_alphanumeric())
                .take(8)
                .collect();
            let p = dir.join(format!(
                "{name}.{}",
                if ext.is_empty() { "bin" } else { &ext }
            ));
            fs::write(&p, &f.bytes).map_err(|e| e.to_string())?;
            files.push(p);
        }
        Value::Custom(c) => match reg.exporter(c.type_name()) {
            Some(exp) => files.extend(exp(value, dir, name).map_err(|e| e.to_string())?),
            None => {
                let p = dir.join(format!("{name}.igv"));
                fs::write(&p, crate::value::encode(value)).map_err(|e| e.to_string())?;
                files.push(p);
            }
        },
    }
    Ok(())
}
