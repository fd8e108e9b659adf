//! Writing named outputs under `--out DIR/<name>/`, atomically per output.

use std::fs;
use std::path::{Path, PathBuf};

use image::{ImageBuffer, Luma, LumaA, Rgb, Rgba};
use thiserror::Error;

use crate::registry::Registry;
use crate::store::StoreError;
use crate::value::{Image, Pixels, Value};

/// Export failures, naming the output and path.
#[derive(Debug, Error)]
pub enum ExportError {
    #[error("output `{name}`: cannot write {path}: {source}")]
    Io {
        name: String,
        path: String,
        source: WriteError,
    },
    #[error("output `{name}`: {source}")]
    Unsafe { name: String, source: UnsafeOutput },
}

/// Why one value could not be written into its folder.
#[derive(Debug, Error)]
pub enum WriteError {
    #[error(transparent)]
    Io(#[from] std::io::Error),
    #[error(transparent)]
    Png(#[from] PngError),
    /// A frame of a sequence could not be read back from the store.
    #[error(transparent)]
    Frame(#[from] StoreError),
}

/// Why an output's destination is refused.
#[derive(Debug, Error)]
pub enum UnsafeOutput {
    #[error("not a plain folder name: output names {0}")]
    Name(&'static str),
    #[error(transparent)]
    Outside(#[from] OutsideError),
}

/// Why a destination is not known to stay inside `--out`.
#[derive(Debug, Error)]
pub enum OutsideError {
    #[error("{path}: {source}")]
    Canonicalize {
        path: String,
        source: std::io::Error,
    },
    #[error("{dest} is a symlink leading outside --out ({target}); pass --allow-outside-out to permit it")]
    Symlink { dest: String, target: String },
}

/// Why an image could not be written as PNG.
#[derive(Debug, Error)]
pub enum PngError {
    #[error(transparent)]
    Image(#[from] image::ImageError),
    #[error("image buffer has the wrong size")]
    BufferSize,
}

/// Write an image as PNG: u16 stays 16-bit, u8 and f32 become 8-bit.
/// Images with more than 4 channels write their first 4.
pub fn write_png(img: &Image, path: &Path) -> Result<(), PngError> {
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
        Some(r) => Ok(r?),
        None => Err(PngError::BufferSize),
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
    let io = |p: &Path, e: WriteError| ExportError::Io {
        name: name.to_string(),
        path: p.display().to_string(),
        source: e,
    };
    // Validation already refuses such names in documents; this also covers
    // names made at run time (e.g. `--target` outputs named after node ids).
    if !crate::validate::safe_output_name(name) {
        return Err(ExportError::Unsafe {
            name: name.to_string(),
            source: UnsafeOutput::Name(crate::doc::names::GRAMMAR),
        });
    }
    fs::create_dir_all(out).map_err(|e| io(out, e.into()))?;
    let dest = out.join(name);
    if !allow_outside {
        check_inside(out, &dest).map_err(|e| ExportError::Unsafe {
            name: name.to_string(),
            source: e.into(),
        })?;
    }
    let tmp = out.join(format!(".{name}.tmp-{}", std::process::id()));
    let _ = fs::remove_dir_all(&tmp);
    fs::create_dir_all(&tmp).map_err(|e| io(&tmp, e.into()))?;
    let mut files = Vec::new();
    let r = write_value(reg, value, &tmp, name, &mut files);
    if let Err(e) = r {
        let _ = fs::remove_dir_all(&tmp);
        return Err(io(&tmp, e));
    }
    if dest.symlink_metadata().is_ok() {
        let old = out.join(format!(".{name}.old-{}", std::process::id()));
        fs::rename(&dest, &old).map_err(|e| io(&dest, e.into()))?;
        let _ = fs::remove_dir_all(&old).or_else(|_| fs::remove_file(&old));
    }
    fs::rename(&tmp, &dest).map_err(|e| io(&dest, e.into()))?;
    Ok(files
        .into_iter()
        .map(|f| dest.join(f.strip_prefix(&tmp).unwrap_or(&f)))
        .collect())
}

/// `dest` must stay inside `out` even through symlinks.
pub fn check_inside(out: &Path, dest: &Path) -> Result<(), OutsideError> {
    let base = fs::canonicalize(out).map_err(|source| OutsideError::Canonicalize {
        path: out.display().to_string(),
        source,
    })?;
    if let Ok(meta) = dest.symlink_metadata() {
        if meta.file_type().is_symlink() {
            let target = fs::canonicalize(dest).unwrap_or_else(|_| dest.to_path_buf());
            if !target.starts_with(&base) {
                return Err(OutsideError::Symlink {
                    dest: dest.display().to_string(),
                    target: target.display().to_string(),
                });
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
) -> Result<(), WriteError> {
    match value {
        Value::Image(img) => {
            let p = dir.join(format!("{name}.png"));
            write_png(img, &p)?;
            files.push(p);
        }
        Value::Frames(seq) => {
            let mut r = seq.reader();
            for i in 0..seq.len {
                let f = r.frame(i)?;
                let p = dir.join(format!("frame_{i:05}.png"));
                write_png(&f, &p)?;
                files.push(p);
            }
        }
        Value::Mesh(m) => {
            let p = dir.join(format!("{name}.obj"));
            fs::write(&p, m.to_obj())?;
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
            )?;
            files.push(p);
        }
        Value::Table(t) => {
            let p = dir.join(format!("{name}.json"));
            fs::write(&p, serde_json::to_string_pretty(&**t).unwrap())?;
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
            fs::write(&p, &f.bytes)?;
            files.push(p);
        }
        Value::Custom(c) => match reg.exporter(c.type_name()) {
            Some(exp) => files.extend(exp(value, dir, name)?),
            None => {
                let p = dir.join(format!("{name}.igv"));
                fs::write(&p, crate::value::encode(value))?;
                files.push(p);
            }
        },
    }
    Ok(())
}
