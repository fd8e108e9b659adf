//! Work-item records: what one farm work item (a chunk of frames of an
//! item-parallel node, or a whole node) produced, or why it failed.
//!
//! Stored under `items/` by the item key, a hash of the node's plan key and the
//! item index, so a resubmission finds the items already done. A record says
//! `ok` with the blocks it wrote, or carries the error and the path of the
//! item's log. Like cache records, the JSON body is followed by its checksum;
//! a damaged record reads back as missing.

use std::fs;

use serde::{Deserialize, Serialize};

use super::{Record, Store, StoreError};
use crate::hash::{ContentId, Hash32};
use crate::value::{Depth, SeqShape};

/// The shape of a sequence, as stored in item records.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShapeRec {
    pub width: u32,
    pub height: u32,
    pub channels: u8,
    /// Bytes per sample: 1, 2 or 4.
    pub depth: u8,
    pub chunk_frames: u32,
    pub tile: u32,
}

impl From<SeqShape> for ShapeRec {
    fn from(s: SeqShape) -> ShapeRec {
        ShapeRec {
            width: s.width,
            height: s.height,
            channels: s.channels,
            depth: s.depth as u8,
            chunk_frames: s.chunk_frames,
            tile: s.tile,
        }
    }
}

impl ShapeRec {
    pub fn shape(&self) -> Option<SeqShape> {
        let depth = match self.depth {
            1 => Depth::U8,
            2 => Depth::U16,
            4 => Depth::F32,
            _ => return None,
        };
        let s = SeqShape {
            width: self.width,
            height: self.height,
            channels: self.channels,
            depth,
            chunk_frames: self.chunk_frames,
            tile: self.tile,
        };
        (s.width > 0 && s.height > 0 && s.channels > 0 && s.chunk_frames > 0 && s.tile > 0)
            .then_some(s)
    }
}

/// The outcome of one work item.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ItemRecord {
    /// Format version.
    pub v: u32,
    pub op: String,
    /// Node id (for messages; the key does not depend on it).
    pub node: String,
    pub item: u64,
    /// Frames `[from, to)` of the node's output this item covers (`None`: the whole node).
    pub frames: Option<(u64, u64)>,
    pub ok: bool,
    /// Item-parallel items: the output sequence's shape and total length.
    pub shape: Option<ShapeRec>,
    pub len: u64,
    /// Item-parallel items: the block ids of this chunk, one per tile.
    pub blocks: Vec<ContentId>,
    pub error: Option<String>,
    /// Where the item's log was written.
    pub log: Option<String>,
    pub host: String,
    pub ms: f64,
    /// Memo items the work item hit and computed ([`crate::RunCtx::memo`]).
    #[serde(default)]
    pub memo: crate::memo::MemoStats,
}

impl ItemRecord {
    /// JSON body, a newline, and the BLAKE3 of the body.
    pub fn to_bytes(&self) -> Vec<u8> {
        let body = serde_json::to_vec(self).expect("item record json");
        let mut out = body.clone();
        out.push(b'\n');
        out.extend_from_slice(Hash32::of(&body).hex().as_bytes());
        out
    }

    /// Parse and verify; `None` for anything damaged.
    pub fn from_bytes(b: &[u8]) -> Option<ItemRecord> {
        let nl = b.iter().rposition(|&c| c == b'\n')?;
        let (body, sum) = (&b[..nl], &b[nl + 1..]);
        if Hash32::of(body).hex().as_bytes() != sum {
            return None;
        }
        let r: ItemRecord = serde_json::from_slice(body).ok()?;
        (r.v == 1).then_some(r)
    }

    /// The blobs this record keeps alive, as a cache record (for GC).
    pub(crate) fn as_gc_record(&self) -> Record {
        Record {
            v: 1,
            op: self.op.clone(),
            exec_key: Hash32::default(),
            outputs: vec![],
            refs: self.blocks.clone(),
            sizes: vec![],
            ms: self.ms,
        }
    }
}

/// Key of work item `item` of the node with plan key `plan_key`.
pub fn item_key(plan_key: &Hash32, item: u64) -> Hash32 {
    let mut h = blake3::Hasher::new();
    h.update(b"inkgraph-item-v1");
    h.update(&plan_key.0);
    h.update(&item.to_le_bytes());
    h.finalize().into()
}

impl Store {
    fn item_path(&self, key: &Hash32) -> std::path::PathBuf {
        self.entry_path("items", key)
    }

    /// Record the outcome of a work item (atomic; replaces an earlier attempt).
    pub fn put_item(&self, key: &Hash32, r: &ItemRecord) -> Result<(), StoreError> {
        if self.root().as_os_str().is_empty() {
            return Err(StoreError::Shape(
                "a memory-only store keeps no work-item records".into(),
            ));
        }
        self.write_atomic(&self.item_path(key), &r.to_bytes())
    }

    /// The outcome of a work item, if recorded and intact.
    pub fn get_item(&self, key: &Hash32) -> Option<ItemRecord> {
        if self.root().as_os_str().is_empty() {
            return None;
        }
        let p = self.item_path(key);
        let b = fs::read(&p).ok()?;
        let r = ItemRecord::from_bytes(&b);
        if r.is_none() {
            let _ = fs::remove_file(&p);
        }
        r
    }

    /// Forget a work item's record (before resubmitting it).
    pub fn remove_item(&self, key: &Hash32) {
        if !self.root().as_os_str().is_empty() {
            let _ = fs::remove_file(self.item_path(key));
        }
    }

    /// Whether any record (intact or not) exists for a work item: a cheap
    /// `stat` for progress polling.
    pub fn has_item(&self, key: &Hash32) -> bool {
        !self.root().as_os_str().is_empty() && self.item_path(key).exists()
    }

    /// An `ok` item record whose blocks are all present.
    pub fn item_done(&self, key: &Hash32) -> Option<ItemRecord> {
        self.get_item(key).filter(|r| {
            r.ok && r
                .blocks
                .iter()
                .all(|b| crate::store::Blobs::has_blob(self, b))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec() -> ItemRecord {
        ItemRecord {
            v: 1,
            op: "frames.median".into(),
            node: "m".into(),
            item: 3,
            frames: Some((48, 64)),
            ok: true,
            shape: Some(ShapeRec {
                width: 8,
                height: 8,
                channels: 3,
                depth: 1,
                chunk_frames: 16,
                tile: 64,
            }),
            len: 100,
            blocks: vec![Hash32::of(b"b")],
            error: None,
            log: Some("logs/x/item-3.log".into()),
            host: "h".into(),
            ms: 1.5,
            memo: crate::memo::MemoStats {
                hit: 2,
                computed: 1,
            },
        }
    }

    #[test]
    fn damaged_item_records_are_rejected() {
        let b = rec().to_bytes();
        assert_eq!(ItemRecord::from_bytes(&b), Some(rec()));
        for cut in 0..b.len() {
            assert_eq!(ItemRecord::from_bytes(&b[..cut]), None);
        }
        let mut flipped = b.clone();
        flipped[7] ^= 1;
        assert_eq!(ItemRecord::from_bytes(&flipped), None);
    }

    #[test]
    fn item_records_round_trip_and_need_their_blocks() {
        let dir = tempfile::tempdir().unwrap();
        let s = Store::open(dir.path(), 1 << 20).unwrap();
        let k = item_key(&Hash32::of(b"plan"), 3);
        assert_ne!(k, item_key(&Hash32::of(b"plan"), 4));
        assert!(s.get_item(&k).is_none() && !s.has_item(&k));
        let mut r = rec();
        s.put_item(&k, &r).unwrap();
        assert!(s.has_item(&k));
        assert_eq!(s.get_item(&k), Some(r.clone()));
        // Its block is not in the store: not done.
        assert!(s.item_done(&k).is_none());
        r.blocks = vec![crate::store::Blobs::put_blob(&s, b"block").unwrap()];
        s.put_item(&k, &r).unwrap();
        assert!(s.item_done(&k).is_some());
        // GC keeps blocks referenced only by item records; stats and verify see them.
        let stray = crate::store::Blobs::put_blob(&s, b"stray").unwrap();
        let rep = s.gc(1 << 20, std::time::Duration::ZERO);
        assert_eq!(rep.objects_removed, 1);
        assert!(
            crate::store::Blobs::has_blob(&s, &r.blocks[0])
                && !crate::store::Blobs::has_blob(&s, &stray)
        );
        assert_eq!(s.stats().item_records, 1);
        assert!(s.verify_all().corrupt.is_empty());
        assert!(Store::in_memory(1 << 20).put_item(&k, &r).is_err());
    }
}
