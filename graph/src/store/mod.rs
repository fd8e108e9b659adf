//! The content-addressed store: blobs on disk by BLAKE3 id, cache records by
//! key, and a bounded in-memory tier of decoded values.
//!
//! Layout under the cache dir:
//! ```text
//! objects/ab/cdef…   blob bytes; the file name is the BLAKE3 of the content
//! plans/ab/cdef…     plan-key record  (which outputs a plan key produced)
//! actions/ab/cdef…   exec-key record  (which outputs an exec key produced)
//! files/ab/cdef…     stat cache of external file hashes (size, mtime → hash)
//! items/ab/cdef…     farm work-item records (result or error + log path)
//! memo/ab/cdef…      memo item records (which blob holds an item's result)
//! logs/…             farm work-item logs; farm/… job scripts and manifests
//! tmp/               files being written
//! ```
//! Every write goes to `tmp/`, is fsynced, then renamed into place, so a
//! reader sees a whole entry or none. Blobs are verified against their id on
//! every read, records carry their own checksum: an entry damaged by a crash or
//! by hand reads back as a miss, never as a wrong value. Two processes may share
//! one store: identical content has an identical name, and rename is atomic.

mod disk;
mod items;
mod memtier;
mod record;

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use thiserror::Error;

use crate::hash::ContentId;

pub use disk::{GcReport, RecordKind, Store, StoreStats, VerifyReport};
pub use items::{item_key, ItemRecord, ShapeRec};
pub use memtier::MemTier;
pub use record::Record;

/// Store failures, naming the path or entry.
#[derive(Debug, Error)]
pub enum StoreError {
    #[error("cache I/O error at {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("corrupt cache entry: {0}")]
    Corrupt(String),
    #[error("missing cache entry {0}")]
    Missing(ContentId),
    #[error("{0}")]
    Shape(String),
}

impl StoreError {
    pub fn io(path: &std::path::Path, source: std::io::Error) -> StoreError {
        StoreError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}

/// Content-addressed blob storage.
pub trait Blobs: Send + Sync {
    /// Store bytes, returning their content id (idempotent).
    fn put_blob(&self, bytes: &[u8]) -> Result<ContentId, StoreError>;
    /// Fetch verified bytes.
    fn get_blob(&self, id: &ContentId) -> Result<Arc<[u8]>, StoreError>;
    /// Whether a blob is present (not verified).
    fn has_blob(&self, id: &ContentId) -> bool;
}

/// An in-memory blob store, for tests and for runs without a cache dir.
#[derive(Default)]
pub struct MemBlobs {
    map: Mutex<HashMap<ContentId, Arc<[u8]>>>,
}

impl Blobs for MemBlobs {
    fn put_blob(&self, bytes: &[u8]) -> Result<ContentId, StoreError> {
        let id = ContentId::of(bytes);
        self.map
            .lock()
            .unwrap()
            .entry(id)
            .or_insert_with(|| Arc::from(bytes));
        Ok(id)
    }
    fn get_blob(&self, id: &ContentId) -> Result<Arc<[u8]>, StoreError> {
        self.map
            .lock()
            .unwrap()
            .get(id)
            .cloned()
            .ok_or(StoreError::Missing(*id))
    }
    fn has_blob(&self, id: &ContentId) -> bool {
        self.map.lock().unwrap().contains_key(id)
    }
}
