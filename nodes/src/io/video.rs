//! Video through the `ffmpeg` program, as a subprocess with an argv vector
//! (never a shell). Raw RGB frames are piped, so nothing links FFmpeg.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use inkgraph_graph::{Image, NodeError};

const INSTALL_HINT: &str = "install FFmpeg (Debian/Ubuntu: `apt-get install ffmpeg`; macOS: `brew install ffmpeg`) and make sure `ffmpeg` and `ffprobe` are on PATH";

/// Whether a path names a video by its extension.
pub fn is_video(p: &Path) -> bool {
    matches!(
        p.extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref(),
        Some("mp4" | "mov" | "mkv" | "avi" | "webm" | "m4v" | "mpg" | "mpeg")
    )
}

/// A path that FFmpeg cannot mistake for an option.
pub fn safe_arg(p: &Path) -> PathBuf {
    if p.to_string_lossy().starts_with('-') {
        Path::new(".").join(p)
    } else {
        p.to_path_buf()
    }
}

fn tool(name: &str) -> Result<Command, NodeError> {
    let c = Command::new(name);
    // Probe that it exists, for a clear message.
    match Command::new(name)
        .arg("-version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
    {
        Ok(_) => Ok(c),
        Err(_) => Err(NodeError::other(format!(
            "`{name}` was not found: {INSTALL_HINT}"
        ))),
    }
}

/// Width and height of the first video stream.
pub fn probe(path: &Path) -> Result<(u32, u32), NodeError> {
    let out = tool("ffprobe")?
        .args([
            "-v",
            "error",
            "-select_streams",
            "v:0",
            "-show_entries",
            "stream=width,height",
            "-of",
            "csv=p=0",
        ])
        .arg(safe_arg(path))
        .output()
        .map_err(|e| NodeError::file(path, format!("cannot run ffprobe: {e}")))?;
    let text = String::from_utf8_lossy(&out.stdout);
    let mut it = text.trim().split(',').map(|s| s.trim().parse::<u32>());
    match (out.status.success(), it.next(), it.next()) {
        (true, Some(Ok(w)), Some(Ok(h))) if w > 0 && h > 0 => Ok((w, h)),
        _ => Err(NodeError::file(
            path,
            format!(
                "not a decodable video: {}",
                String::from_utf8_lossy(&out.stderr)
                    .trim()
                    .lines()
                    .last()
                    .unwrap_or("no video stream")
            ),
        )),
    }
}

/// Decode frames `[from, to)` (all when `to` is None), calling `each` per frame.
/// Stops early when `each` returns false.
pub fn decode(
    path: &Path,
    from: usize,
    to: Option<usize>,
    mut each: impl FnMut(usize, Image) -> Result<bool, NodeError>,
) -> Result<usize, NodeError> {
    let (w, h) = probe(path)?;
    let mut child = tool("ffmpeg")?
        .args(["-v", "error", "-nostdin", "-i"])
        .arg(safe_arg(path))
        .args([
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "-vsync",
            "passthrough",
            "pipe:1",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| NodeError::file(path, format!("cannot run ffmpeg: {e}")))?;
    let mut stdout = child.stdout.take().expect("piped");
    let frame_bytes = w as usize * h as usize * 3;
    let mut buf = vec![0u8; frame_bytes];
    let mut i = 0;
    let mut kept = 0;
    loop {
        if to.is_some_and(|t| i >= t) {
            break;
        }
        match stdout.read_exact(&mut buf) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => break,
            Err(e) => {
                return Err(NodeError::file(
                    path,
                    format!("reading decoded frames: {e}"),
                ))
            }
        }
        if i >= from {
            kept += 1;
            if !each(i, Image::from_u8(w, h, 3, buf.clone()))? {
                break;
            }
        }
        i += 1;
    }
    drop(stdout);
    let _ = child.kill();
    let out = child
        .wait_with_output()
        .map_err(|e| NodeError::file(path, e))?;
    if kept == 0 {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(NodeError::file(
            path,
            format!(
                "no frames decoded{}",
                if err.trim().is_empty() {
                    String::new()
                } else {
                    format!(": {}", err.trim())
                }
            ),
        ));
    }
    Ok(kept)
}

/// Encode RGB8 frames as H.264 MP4 bytes.
pub fn encode_mp4(
    frames: &mut dyn Iterator<Item = Result<Image, NodeError>>,
    width: u32,
    height: u32,
    fps: f64,
    scratch: &Path,
) -> Result<Vec<u8>, NodeError> {
    // MP4 needs a seekable output: write to a private temp file, read it back.
    std::fs::create_dir_all(scratch).map_err(|e| NodeError::file(scratch, e))?;
    let tmp = scratch.join(format!("enc-{}-{}.mp4", std::process::id(), rand_suffix()));
    let (w2, h2) = (width & !1, height & !1);
    let mut child = tool("ffmpeg")?
        .args([
            "-v",
            "error",
            "-nostdin",
            "-y",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "-s",
            &format!("{width}x{height}"),
            "-r",
            &format!("{fps}"),
            "-i",
            "pipe:0",
        ])
        .args([
            "-vf",
            &format!("crop={w2}:{h2}:0:0"),
            "-c:v",
            "libx264",
            "-pix_fmt",
            "yuv420p",
            "-crf",
            "18",
            "-f",
            "mp4",
        ])
        .arg(&tmp)
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| NodeError::other(format!("cannot run ffmpeg: {e}")))?;
    {
        let mut stdin = child.stdin.take().expect("piped");
        for f in frames {
            let f = f?;
            let rgb: Vec<u8> = f
                .to_rgba8()
                .chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect();
            if stdin.write_all(&rgb).is_err() {
                break;
            }
        }
    }
    let out = child.wait_with_output().map_err(NodeError::other)?;
    let res = if out.status.success() {
        std::fs::read(&tmp).map_err(|e| NodeError::file(&tmp, e))
    } else {
        Err(NodeError::other(format!(
            "ffmpeg failed to encode MP4: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        )))
    };
    let _ = std::fs::remove_file(&tmp);
    res
}

fn rand_suffix() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}
