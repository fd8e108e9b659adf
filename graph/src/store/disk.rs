//! The on-disk store.

use std::collections::HashSet;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, SystemTime};

use serde::Serialize;

use super::{Blobs, MemTier, Record, StoreError};
use crate::hash::{ContentId, Hash32};

/// Which record table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RecordKind {
    Plan,
    Action,
    /// A memo item of a node run ([`crate::RunCtx::memo`]): its result blob.
    Memo,
}

impl RecordKind {
    fn dir(self) -> &'static str {
        match self {
            RecordKind::Plan => "plans",
            RecordKind::Action => "actions",
            RecordKind::Memo => "memo",
        }
    }
}

/// A store rooted at a cache directory.
pub struct Store {
    root: PathBuf,
    /// `Some` for a memory-only store (no cache dir): nothing touches disk.
    memory: Option<MemOnly>,
    /// fsync files before rename (default true).
    pub durable: bool,
    counter: AtomicU64,
    pub mem: MemTier,
}

#[derive(Default)]
struct MemOnly {
    blobs: super::MemBlobs,
    records: std::sync::Mutex<std::collections::HashMap<(RecordKind, Hash32), Record>>,
}

/// Sizes and counts, for `inkgraph cache stats`.
#[derive(Debug, Default, Serialize)]
pub struct StoreStats {
    pub root: String,
    pub objects: u64,
    pub object_bytes: u64,
    pub plan_records: u64,
    pub action_records: u64,
    /// Farm work-item records (`items/`).
    pub item_records: u64,
    /// Memo item records (`memo/`).
    pub memo_records: u64,
    pub tmp_files: u64,
}

/// What `gc` removed.
#[derive(Debug, Default, Serialize)]
pub struct GcReport {
    pub records_removed: u64,
    pub objects_removed: u64,
    pub bytes_freed: u64,
    pub bytes_kept: u64,
}

/// Result of checking every entry.
#[derive(Debug, Default, Serialize)]
pub struct VerifyReport {
    pub objects_checked: u64,
    pub records_checked: u64,
    /// Paths of entries whose content does not match their name or checksum.
    pub corrupt: Vec<String>,
}

/// Every record table (GC and verification walk them all).
const RECORD_DIRS: [&str; 4] = ["plans", "actions", "items", "memo"];

const TMP_GRACE: Duration = Duration::from_secs(3600);

impl Store {
    /// Open (creating) a store. Fails clearly when the directory is unwritable.
    pub fn open(root: &Path, mem_budget: usize) -> Result<Store, StoreError> {
        for d in ["objects", "plans", "actions", "memo", "files", "tmp"] {
            let p = root.join(d);
            fs::create_dir_all(&p).map_err(|e| StoreError::io(&p, e))?;
        }
        let s = Store {
            root: root.to_path_buf(),
            memory: None,
            durable: false,
            counter: AtomicU64::new(0),
            mem: MemTier::new(mem_budget),
        };
        // Probe writability now, so a read-only cache fails before any work.
        let probe = s.tmp_path();
        fs::write(&probe, b"probe").map_err(|e| StoreError::io(&s.root.join("tmp"), e))?;
        let _ = fs::remove_file(&probe);
        Ok(s)
    }

    /// A store held in memory only (for `--no-cache` runs and benchmarks).
    pub fn in_memory(mem_budget: usize) -> Store {
        Store {
            root: PathBuf::new(),
            memory: Some(MemOnly::default()),
            durable: false,
            counter: AtomicU64::new(0),
            mem: MemTier::new(mem_budget),
        }
    }

    /// The default cache dir: `$INKGRAPH_CACHE`, else `$XDG_CACHE_HOME/inkgraph`,
    /// else `~/.cache/inkgraph`, else `.inkgraph-cache`.
    pub fn default_dir() -> PathBuf {
        if let Some(p) = std::env::var_os("INKGRAPH_CACHE") {
            return PathBuf::from(p);
        }
        if let Some(p) = std::env::var_os("XDG_CACHE_HOME") {
            return PathBuf::from(p).join("inkgraph");
        }
        if let Some(h) = std::env::var_os("HOME") {
            return PathBuf::from(h).join(".cache").join("inkgraph");
        }
        PathBuf::from(".inkgraph-cache")
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    fn tmp_path(&self) -> PathBuf {
        let n = self.counter.fetch_add(1, Ordering::Relaxed);
        let nanos = SystemTime::now()
            .duration_since(SystemTime::UNIX_EPOCH)
            .map(|d| d.subsec_nanos())
            .unwrap_or(0);
        self.root.join("tmp").join(format!(
            "{}-{}-{n}-{nanos}.tmp",
            host_tag(),
            std::process::id()
        ))
    }

    pub(crate) fn entry_path(&self, dir: &str, id: &Hash32) -> PathBuf {
        let h = id.hex();
        self.root.join(dir).join(&h[..2]).join(&h[2..])
    }

    /// Write `bytes` to `dest` atomically: temp file, (fsync when `durable`), rename.
    /// Integrity never depends on fsync: blobs are verified against their name
    /// and records against their checksum on every read, so a file torn by a
    /// crash or power loss reads back as a miss. `durable` only keeps finished
    /// work across power loss, at a cost of milliseconds per entry.
    pub(super) fn write_atomic(&self, dest: &Path, bytes: &[u8]) -> Result<(), StoreError> {
        let parent = dest.parent().expect("entry has a parent");
        fs::create_dir_all(parent).map_err(|e| StoreError::io(parent, e))?;
        let tmp = self.tmp_path();
        let res = (|| -> std::io::Result<()> {
            let mut f = fs::File::create(&tmp)?;
            f.write_all(bytes)?;
            if self.durable {
                f.sync_data()?;
            }
            drop(f);
            fs::rename(&tmp, dest)?;
            if self.durable {
                if let Ok(d) = fs::File::open(parent) {
                    let _ = d.sync_all();
                }
            }
            Ok(())
        })();
        if let Err(e) = res {
            let _ = fs::remove_file(&tmp);
            return Err(StoreError::io(dest, e));
        }
        Ok(())
    }

    pub fn get_record(&self, kind: RecordKind, key: &Hash32) -> Option<Record> {
        if let Some(m) = &self.memory {
            return m.records.lock().unwrap().get(&(kind, *key)).cloned();
        }
        let p = self.entry_path(kind.dir(), key);
        let b = fs::read(&p).ok()?;
        match Record::from_bytes(&b) {
            Some(r) => {
                // Touch for LRU garbage collection.
                if let Ok(f) = fs::File::options().append(true).open(&p) {
                    let _ = f.set_modified(SystemTime::now());
                }
                Some(r)
            }
            None => {
                let _ = fs::remove_file(&p);
                None
            }
        }
    }

    pub fn put_record(&self, kind: RecordKind, key: &Hash32, r: &Record) -> Result<(), StoreError> {
        if let Some(m) = &self.memory {
            m.records.lock().unwrap().insert((kind, *key), r.clone());
            return Ok(());
        }
        self.write_atomic(&self.entry_path(kind.dir(), key), &r.to_bytes())
    }

    /// Whether all blobs a record references are present.
    pub fn record_complete(&self, r: &Record) -> bool {
        r.outputs.iter().chain(&r.refs).all(|id| self.has_blob(id))
    }

    /// Content hash of an external file, with a (size, mtime) fast path.
    pub fn file_hash(&self, path: &Path) -> std::io::Result<Hash32> {
        let meta = fs::metadata(path)?;
        if self.memory.is_some() {
            let mut hasher = blake3::Hasher::new();
            std::io::copy(&mut fs::File::open(path)?, &mut hasher)?;
            return Ok(hasher.finalize().into());
        }
        let mtime = meta
            .modified()
            .ok()
            .and_then(|t| t.duration_since(SystemTime::UNIX_EPOCH).ok())
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let canon = fs::canonicalize(path)?;
        let key = Hash32::of(format!("{}\0{}\0{}", canon.display(), meta.len(), mtime).as_bytes());
        let p = self.entry_path("files", &key);
        if let Ok(b) = fs::read(&p) {
            if let Some(h) = std::str::from_utf8(&b).ok().and_then(Hash32::from_hex) {
                return Ok(h);
            }
        }
        let mut hasher = blake3::Hasher::new();
        let mut f = fs::File::open(path)?;
        std::io::copy(&mut f, &mut hasher)?;
        let h: Hash32 = hasher.finalize().into();
        let _ = self.write_atomic(&p, h.hex().as_bytes());
        Ok(h)
    }

    fn walk(&self, dir: &str) -> Vec<(PathBuf, fs::Metadata)> {
        let mut out = Vec::new();
        if self.memory.is_some() {
            return out;
        }
        let Ok(rd) = fs::read_dir(self.root.join(dir)) else {
            return out;
        };
        for sub in rd.flatten() {
            let Ok(rd2) = fs::read_dir(sub.path()) else {
                continue;
            };
            for e in rd2.flatten() {
                if let Ok(m) = e.metadata() {
                    if m.is_file() {
                        out.push((e.path(), m));
                    }
                }
            }
        }
        out.sort_by(|a, b| a.0.cmp(&b.0));
        out
    }

    fn id_of(path: &Path) -> Option<Hash32> {
        let a = path.parent()?.file_name()?.to_str()?;
        let b = path.file_name()?.to_str()?;
        Hash32::from_hex(&format!("{a}{b}"))
    }

    pub fn stats(&self) -> StoreStats {
        let objs = self.walk("objects");
        StoreStats {
            root: self.root.display().to_string(),
            objects: objs.len() as u64,
            object_bytes: objs.iter().map(|(_, m)| m.len()).sum(),
            plan_records: self.walk("plans").len() as u64,
            action_records: self.walk("actions").len() as u64,
            item_records: self.walk("items").len() as u64,
            memo_records: self.walk("memo").len() as u64,
            tmp_files: fs::read_dir(self.root.join("tmp"))
                .map(|r| r.count() as u64)
                .unwrap_or(0),
        }
    }

    /// Keep the most recently used records whose blobs fit in `max_bytes`;
    /// remove older records, then every blob no kept record references that is
    /// older than `grace` (blobs of a run still in progress are younger).
    pub fn gc(&self, max_bytes: u64, grace: Duration) -> GcReport {
        let now = SystemTime::now();
        let mut recs: Vec<(PathBuf, SystemTime, Option<Record>)> = RECORD_DIRS
            .iter()
            .flat_map(|d| self.walk(d).into_iter().map(move |e| (*d, e)))
            .map(|(d, (p, m))| {
                let r = fs::read(&p).ok().and_then(|b| parse_any_record(d, &b));
                (p, m.modified().unwrap_or(now), r)
            })
            .collect();
        recs.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        let objects: std::collections::HashMap<Hash32, u64> = self
            .walk("objects")
            .iter()
            .filter_map(|(p, m)| Some((Self::id_of(p)?, m.len())))
            .collect();
        let mut keep: HashSet<Hash32> = HashSet::new();
        let mut kept = 0u64;
        let mut rep = GcReport::default();
        for (path, _, rec) in &recs {
            let Some(r) = rec else {
                let _ = fs::remove_file(path);
                rep.records_removed += 1;
                continue;
            };
            let new: Vec<Hash32> = r
                .outputs
                .iter()
                .chain(&r.refs)
                .filter(|id| !keep.contains(*id))
                .copied()
                .collect();
            let add: u64 = new
                .iter()
                .map(|id| objects.get(id).copied().unwrap_or(0))
                .sum();
            if kept + add <= max_bytes {
                kept += add;
                keep.extend(new);
            } else {
                let _ = fs::remove_file(path);
                rep.records_removed += 1;
            }
        }
        for (p, m) in self.walk("objects") {
            let Some(id) = Self::id_of(&p) else { continue };
            let young = now
                .duration_since(m.modified().unwrap_or(now))
                .unwrap_or_default()
                < grace;
            if !keep.contains(&id) && !young && fs::remove_file(&p).is_ok() {
                rep.objects_removed += 1;
                rep.bytes_freed += m.len();
            }
        }
        if let Ok(rd) = fs::read_dir(self.root.join("tmp")) {
            for e in rd.flatten() {
                let old = e
                    .metadata()
                    .ok()
                    .and_then(|m| m.modified().ok())
                    .is_some_and(|t| {
                        now.duration_since(t).unwrap_or_default()
                            > TMP_GRACE.min(grace.max(Duration::from_secs(1)))
                    });
                if old {
                    let _ = fs::remove_file(e.path());
                }
            }
        }
        rep.bytes_kept = kept;
        rep
    }

    /// Check every blob against its name and every record's checksum.
    pub fn verify_all(&self) -> VerifyReport {
        let mut rep = VerifyReport::default();
        for (p, _) in self.walk("objects") {
            rep.objects_checked += 1;
            let ok = match (Self::id_of(&p), fs::read(&p)) {
                (Some(id), Ok(b)) => Hash32::of(&b) == id,
                _ => false,
            };
            if !ok {
                rep.corrupt.push(p.display().to_string());
            }
        }
        for d in RECORD_DIRS {
            for (p, _) in self.walk(d) {
                rep.records_checked += 1;
                if fs::read(&p)
                    .ok()
                    .and_then(|b| parse_any_record(d, &b))
                    .is_none()
                {
                    rep.corrupt.push(p.display().to_string());
                }
            }
        }
        rep
    }
}

/// A record of table `dir` (work-item records as the blobs they keep alive).
fn parse_any_record(dir: &str, b: &[u8]) -> Option<Record> {
    if dir == "items" {
        super::ItemRecord::from_bytes(b).map(|r| r.as_gc_record())
    } else {
        Record::from_bytes(b)
    }
}

/// The host name, so temp names of processes on different machines sharing
/// one store (a farm's shared filesystem) never collide.
fn host_tag() -> &'static str {
    static HOST: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    HOST.get_or_init(|| {
        let h = fs::read_to_string("/proc/sys/kernel/hostname")
            .ok()
            .or_else(|| std::env::var("HOSTNAME").ok())
            .unwrap_or_default();
        let h: String = h
            .trim()
            .chars()
            .filter(|c| c.is_ascii_alphanumeric() || *c == '-')
            .take(32)
            .collect();
        if h.is_empty() {
            "host".into()
        } else {
            h
        }
    })
}

impl Blobs for Store {
    fn put_blob(&self, bytes: &[u8]) -> Result<ContentId, StoreError> {
        if let Some(m) = &self.memory {
            return m.blobs.put_blob(bytes);
        }
        let id = ContentId::of(bytes);
        let p = self.entry_path("objects", &id);
        if p.exists() {
            return Ok(id);
        }
        self.write_atomic(&p, bytes)?;
        Ok(id)
    }

    fn get_blob(&self, id: &ContentId) -> Result<Arc<[u8]>, StoreError> {
        if let Some(m) = &self.memory {
            return m.blobs.get_blob(id);
        }
        let p = self.entry_path("objects", id);
        let b = match fs::read(&p) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(StoreError::Missing(*id))
            }
            Err(e) => return Err(StoreError::io(&p, e)),
        };
        if ContentId::of(&b) != *id {
            let _ = fs::remove_file(&p);
            return Err(StoreError::Corrupt(format!(
                "{} does not match its content hash (removed)",
                p.display()
            )));
        }
        Ok(Arc::from(b))
    }

    fn has_blob(&self, id: &ContentId) -> bool {
        if let Some(m) = &self.memory {
            return m.blobs.has_blob(id);
        }
        self.entry_path("objects", id).exists()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blobs_verify_and_gc() {
        let dir = tempfile::tempdir().unwrap();
        let s = Store::open(dir.path(), 1 << 20).unwrap();
        let id = s.put_blob(b"hello").unwrap();
        assert_eq!(&*s.get_blob(&id).unwrap(), b"hello");
        // Damage the blob: it reads back as an error and is removed.
        let p = s.entry_path("objects", &id);
        fs::write(&p, b"hellO").unwrap();
        assert!(matches!(s.get_blob(&id), Err(StoreError::Corrupt(_))));
        assert!(!p.exists());
        let id = s.put_blob(b"hello").unwrap();
        let r = Record {
            v: 1,
            op: "x".into(),
            exec_key: id,
            outputs: vec![id],
            refs: vec![],
            sizes: vec![5],
            ms: 0.0,
        };
        s.put_record(RecordKind::Plan, &id, &r).unwrap();
        assert_eq!(s.get_record(RecordKind::Plan, &id), Some(r));
        let other = s.put_blob(b"unreferenced").unwrap();
        let rep = s.gc(1 << 20, Duration::ZERO);
        assert_eq!(rep.objects_removed, 1);
        assert!(!s.has_blob(&other) && s.has_blob(&id));
        let rep = s.gc(0, Duration::ZERO);
        assert_eq!(rep.records_removed, 1);
        assert_eq!(s.stats().objects, 0);
        assert!(s.verify_all().corrupt.is_empty());
    }
}
