//! Content-keyed sub-results inside one node run ([`crate::RunCtx::memo`]).
//!
//! A node whose work splits into items (one registration per drawn exemplar
//! frame, say) keys each item by the canonical bytes of everything the item
//! depends on; the engine adds the op's name and version and hashes them with
//! BLAKE3 into a memo key. The item's result is stored as a blob (its JSON
//! serialization) and a checksummed record in the store's `memo/` table, so
//! a later run of the node, on any executor, thread count or farm worker,
//! computes only the items whose key changed. Damaged records or blobs read
//! back as a miss and the item is recomputed.

use std::collections::HashSet;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use crossbeam_channel::Sender;
use serde::{de::DeserializeOwned, Deserialize, Serialize};

use crate::events::Event;
use crate::hash::Hash32;
use crate::node::{NodeError, OpSpec};
use crate::store::{Blobs, Record, RecordKind, Store};

/// A node run's memo calls: `computed` counts the distinct items it computed,
/// `hit` every other call (served from the store, or an item already computed
/// earlier in the same run). Both are the same at any thread count.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MemoStats {
    pub hit: u64,
    pub computed: u64,
}

impl MemoStats {
    /// No memo call at all (the node does not memoize).
    pub fn is_empty(&self) -> bool {
        self.hit == 0 && self.computed == 0
    }
}

impl std::ops::AddAssign for MemoStats {
    fn add_assign(&mut self, o: MemoStats) {
        self.hit += o.hit;
        self.computed += o.computed;
    }
}

/// The memo key of an item: BLAKE3 over a domain tag and the length-prefixed
/// op name, op version, scope and caller's key bytes.
pub fn memo_key(op: &str, version: u32, scope: &str, key: &[u8]) -> Hash32 {
    let mut h = blake3::Hasher::new();
    h.update(b"inkgraph-memo-v1");
    for part in [op.as_bytes(), &version.to_le_bytes(), scope.as_bytes(), key] {
        h.update(&(part.len() as u64).to_le_bytes());
        h.update(part);
    }
    h.finalize().into()
}

/// One node run's memo: where items are stored, whom to tell, and counts.
pub struct Memo {
    store: Option<Arc<Store>>,
    op: &'static str,
    version: u32,
    node: String,
    events: Option<Sender<Event>>,
    /// Recompute (and overwrite) every item: `--force` and `--verify-cache` runs.
    refresh: bool,
    /// Items this run already looked up: later calls for them count as hits.
    seen: Mutex<HashSet<Hash32>>,
    hit: AtomicU64,
    computed: AtomicU64,
}

impl Memo {
    /// Items of node `node` (op `spec`) stored in `store`, reported on `events`.
    pub fn new(
        store: Arc<Store>,
        spec: &OpSpec,
        node: &str,
        events: Option<Sender<Event>>,
    ) -> Memo {
        Memo {
            store: Some(store),
            op: spec.name,
            version: spec.version,
            node: node.to_string(),
            events,
            refresh: false,
            seen: Mutex::default(),
            hit: AtomicU64::new(0),
            computed: AtomicU64::new(0),
        }
    }

    /// No store: every item is computed (a node run outside an engine, in tests).
    pub fn off(op: &'static str) -> Memo {
        Memo {
            store: None,
            op,
            version: 0,
            node: String::new(),
            events: None,
            refresh: false,
            seen: Mutex::default(),
            hit: AtomicU64::new(0),
            computed: AtomicU64::new(0),
        }
    }

    /// Recompute every item even when stored (`--force`, `--verify-cache`).
    pub fn set_refresh(&mut self, refresh: bool) {
        self.refresh = refresh;
    }

    /// Items hit and computed so far.
    pub fn stats(&self) -> MemoStats {
        MemoStats {
            hit: self.hit.load(Ordering::Relaxed),
            computed: self.computed.load(Ordering::Relaxed),
        }
    }

    /// The stored result of item (`scope`, `key`), or `f`'s, stored.
    pub fn run<T: Serialize + DeserializeOwned>(
        &self,
        scope: &str,
        key: &[u8],
        f: impl FnOnce() -> Result<T, NodeError>,
    ) -> Result<T, NodeError> {
        let item = memo_key(self.op, self.version, scope, key);
        let again = self.seen().contains(&item);
        let stored = (!self.refresh || again).then(|| self.load(&item)).flatten();
        // The first call of an item decides whether it is computed; a call
        // racing it on another thread computes too, and counts as a hit.
        let first = self.seen().insert(item);
        let hit = stored.is_some() || !first;
        let counter = if hit { &self.hit } else { &self.computed };
        counter.fetch_add(1, Ordering::Relaxed);
        self.report(scope, item, hit);
        if let Some(v) = stored {
            return Ok(v);
        }
        let v = f()?;
        let bytes = serde_json::to_vec(&v).map_err(|e| {
            NodeError::other(format!("memo `{scope}`: cannot serialize the result: {e}"))
        })?;
        // Return what a hit would return, so a hit and a miss give the same
        // value. A result JSON cannot carry (a NaN or infinite float) is
        // returned as computed and not stored: that item is never a hit.
        match serde_json::from_slice::<T>(&bytes) {
            Ok(back) => {
                self.save(&item, &bytes)?;
                Ok(back)
            }
            Err(_) => Ok(v),
        }
    }

    fn seen(&self) -> std::sync::MutexGuard<'_, HashSet<Hash32>> {
        self.seen.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn load<T: DeserializeOwned>(&self, item: &Hash32) -> Option<T> {
        let store = self.store.as_ref()?;
        let r = store.get_record(RecordKind::Memo, item)?;
        let [id] = r.outputs.as_slice() else {
            return None;
        };
        let bytes = store.get_blob(id).ok()?;
        serde_json::from_slice(&bytes).ok()
    }

    fn save(&self, item: &Hash32, bytes: &[u8]) -> Result<(), NodeError> {
        let Some(store) = &self.store else {
            return Ok(());
        };
        let id = store.put_blob(bytes)?;
        let rec = Record::new(
            self.op,
            *item,
            vec![id],
            vec![],
            vec![bytes.len() as u64],
            0.0,
        );
        store.put_record(RecordKind::Memo, item, &rec)?;
        Ok(())
    }

    fn report(&self, scope: &str, item: Hash32, hit: bool) {
        if let Some(tx) = &self.events {
            let _ = tx.send(Event::Memo {
                node: self.node.clone(),
                scope: scope.to_string(),
                item,
                hit,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    fn spec(version: u32) -> OpSpec {
        OpSpec::new("t.memo", "").version(version)
    }

    /// A closure that must not run (the item is a hit).
    fn unreachable() -> Result<Vec<f32>, NodeError> {
        Err(NodeError::other("recomputed a stored item"))
    }

    #[test]
    fn a_stored_item_is_a_hit_keyed_by_op_version_scope_and_key() {
        let store = Arc::new(Store::in_memory(1 << 20));
        let m = Memo::new(store.clone(), &spec(1), "n", None);
        let v = m.run("reg", b"frame 1", || Ok(vec![1.5f32, -0.1, 3e-7]));
        assert_eq!(v.unwrap(), vec![1.5f32, -0.1, 3e-7]);
        let m = Memo::new(store.clone(), &spec(1), "other node", None);
        assert_eq!(
            m.run("reg", b"frame 1", unreachable).unwrap(),
            vec![1.5f32, -0.1, 3e-7]
        );
        assert_eq!(
            m.stats(),
            MemoStats {
                hit: 1,
                computed: 0
            }
        );
        // Another version, scope or key is another item.
        for (ver, scope, key) in [
            (2, "reg", "frame 1"),
            (1, "fit", "frame 1"),
            (1, "reg", "frame 2"),
        ] {
            let m = Memo::new(store.clone(), &spec(ver), "n", None);
            assert!(
                m.run(scope, key.as_bytes(), unreachable).is_err(),
                "{ver} {scope} {key}"
            );
        }
        assert_ne!(memo_key("a", 1, "bc", b""), memo_key("ab", 1, "c", b""));
        assert_eq!(
            store.stats().memo_records,
            0,
            "memory store: nothing on disk"
        );
    }

    #[test]
    fn damaged_records_and_blobs_read_back_as_missing() {
        let dir = tempfile::tempdir().unwrap();
        let store = Arc::new(Store::open(dir.path(), 1 << 20).unwrap());
        let run = |key: &[u8], x: f64| {
            let m = Memo::new(store.clone(), &spec(1), "n", None);
            let v = m.run("s", key, || Ok(x)).unwrap();
            (v, m.stats())
        };
        run(b"a", 1.0);
        run(b"b", 2.0);
        assert_eq!(store.stats().memo_records, 2);
        let rec = store.entry_path("memo", &memo_key("t.memo", 1, "s", b"a"));
        let blob_of = |k: &[u8]| {
            let r = store.get_record(RecordKind::Memo, &memo_key("t.memo", 1, "s", k));
            store.entry_path("objects", &r.unwrap().outputs[0])
        };
        let blob = blob_of(b"b");
        let mut bytes = std::fs::read(&rec).unwrap();
        bytes[3] ^= 1;
        std::fs::write(&rec, bytes).unwrap();
        std::fs::write(&blob, b"9.0").unwrap();
        // Both recompute (a hit would return 1.0 / 9.0), and are stored again.
        assert_eq!(
            run(b"a", 10.0),
            (
                10.0,
                MemoStats {
                    hit: 0,
                    computed: 1
                }
            )
        );
        assert_eq!(
            run(b"b", 20.0),
            (
                20.0,
                MemoStats {
                    hit: 0,
                    computed: 1
                }
            )
        );
        assert_eq!(
            run(b"a", 0.0),
            (
                10.0,
                MemoStats {
                    hit: 1,
                    computed: 0
                }
            )
        );
        assert_eq!(
            run(b"b", 0.0),
            (
                20.0,
                MemoStats {
                    hit: 1,
                    computed: 0
                }
            )
        );
        assert!(store.verify_all().corrupt.is_empty());
        // GC keeps a recent memo record's blob within budget, drops it at 0 bytes.
        store.gc(1 << 20, std::time::Duration::ZERO);
        assert_eq!(run(b"a", 0.0).1.hit, 1);
        store.gc(0, std::time::Duration::ZERO);
        assert_eq!(store.stats().memo_records, 0);
        assert_eq!(
            run(b"a", 5.0),
            (
                5.0,
                MemoStats {
                    hit: 0,
                    computed: 1
                }
            )
        );
    }

    #[test]
    fn results_json_cannot_carry_are_returned_but_not_stored() {
        let store = Arc::new(Store::in_memory(1 << 20));
        for _ in 0..2 {
            let m = Memo::new(store.clone(), &spec(1), "n", None);
            let v = m.run("s", b"k", || Ok(vec![f64::NAN, 1.0])).unwrap();
            assert!(v[0].is_nan() && v[1] == 1.0);
            assert_eq!(
                m.stats(),
                MemoStats {
                    hit: 0,
                    computed: 1
                }
            );
        }
        let m = Memo::new(store, &spec(1), "n", None);
        let e = m.run("s", b"k", || {
            Err::<f64, _>(NodeError::other("kernel failed"))
        });
        assert_eq!(e.unwrap_err().to_string(), "kernel failed");
    }

    /// 64 calls over 8 distinct items, from `threads` threads.
    fn counts(threads: usize, refresh: bool, store: &Arc<Store>) -> (MemoStats, Vec<u64>) {
        let mut m = Memo::new(store.clone(), &spec(1), "n", None);
        m.set_refresh(refresh);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let out: Vec<u64> = pool.install(|| {
            (0..64u64)
                .into_par_iter()
                .map(|i| {
                    m.run("s", &(i % 8).to_le_bytes(), || Ok((i % 8) * 3))
                        .unwrap()
                })
                .collect()
        });
        (m.stats(), out)
    }

    #[test]
    fn counts_and_values_are_the_same_at_any_thread_count() {
        let want: Vec<u64> = (0..64).map(|i| (i % 8) * 3).collect();
        for threads in [1, 2, 4, 8] {
            let store = Arc::new(Store::in_memory(1 << 20));
            let first = MemoStats {
                hit: 56,
                computed: 8,
            };
            assert_eq!(
                counts(threads, false, &store),
                (first, want.clone()),
                "{threads}"
            );
            let again = MemoStats {
                hit: 64,
                computed: 0,
            };
            assert_eq!(
                counts(threads, false, &store),
                (again, want.clone()),
                "{threads}"
            );
            // `--force`: each distinct item is recomputed once.
            assert_eq!(
                counts(threads, true, &store),
                (first, want.clone()),
                "{threads}"
            );
        }
    }

    #[test]
    fn calls_are_reported_as_events() {
        let (tx, rx) = crossbeam_channel::unbounded();
        let store = Arc::new(Store::in_memory(1 << 20));
        for _ in 0..2 {
            let m = Memo::new(store.clone(), &spec(3), "reg", Some(tx.clone()));
            m.run("frame", b"1", || Ok(1u8)).unwrap();
        }
        drop(tx);
        let item = memo_key("t.memo", 3, "frame", b"1");
        let got: Vec<String> = rx
            .iter()
            .map(|e| serde_json::to_string(&e).unwrap())
            .collect();
        let want = |hit| {
            format!(
                r#"{{"event":"memo","node":"reg","scope":"frame","item":"{item}","hit":{hit}}}"#
            )
        };
        assert_eq!(got, vec![want(false), want(true)]);
    }
}
