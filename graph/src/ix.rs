//! Typed indices of the compiled graph: a node, an output port of a node, and a
//! half-open frame range. They replace bare `usize` pairs, which used to mean
//! (node, port) in one place and (first frame, end frame) in another.

use std::fmt;

/// A node of a validated graph, by its position in document order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct NodeIx(usize);

impl NodeIx {
    pub const fn new(i: usize) -> NodeIx {
        NodeIx(i)
    }
    /// The position in document order (index into per-node tables).
    pub const fn index(self) -> usize {
        self.0
    }
}

impl fmt::Display for NodeIx {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "#{}", self.0)
    }
}

/// Per-node tables (`Vec<T>` with one entry per node, document order) are
/// indexed by `NodeIx` directly.
impl<T> std::ops::Index<NodeIx> for Vec<T> {
    type Output = T;
    fn index(&self, i: NodeIx) -> &T {
        &self[i.0]
    }
}

impl<T> std::ops::IndexMut<NodeIx> for Vec<T> {
    fn index_mut(&mut self, i: NodeIx) -> &mut T {
        &mut self[i.0]
    }
}

/// An output port of a node, by its position in the op's declared outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct PortIx(usize);

impl PortIx {
    pub const fn new(i: usize) -> PortIx {
        PortIx(i)
    }
    pub const fn index(self) -> usize {
        self.0
    }
}

/// One output port of one node: what a connection or a named output points at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct PortRef {
    pub node: NodeIx,
    pub port: PortIx,
}

impl PortRef {
    pub const fn new(node: NodeIx, port: PortIx) -> PortRef {
        PortRef { node, port }
    }
}

/// Frames `[start, end)`, as `--frames A..B` and work items give them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FrameRange {
    pub start: usize,
    pub end: usize,
}

impl FrameRange {
    /// `None` unless `start < end`.
    pub fn new(start: usize, end: usize) -> Option<FrameRange> {
        (start < end).then_some(FrameRange { start, end })
    }
    /// The chunk `[start, end)` clamped to `len`; may be empty.
    pub fn clamped(start: usize, end: usize, len: usize) -> FrameRange {
        FrameRange {
            start: start.min(len),
            end: end.min(len).max(start.min(len)),
        }
    }
    pub fn len(&self) -> usize {
        self.end - self.start
    }
    pub fn is_empty(&self) -> bool {
        self.end == self.start
    }
    pub fn contains(&self, t: usize) -> bool {
        (self.start..self.end).contains(&t)
    }
    pub fn iter(&self) -> std::ops::Range<usize> {
        self.start..self.end
    }
}

impl fmt::Display for FrameRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}..{}", self.start, self.end)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_range_is_half_open_and_refuses_empty() {
        let r = FrameRange::new(3, 7).unwrap();
        assert_eq!((r.len(), r.contains(3), r.contains(7)), (4, true, false));
        assert_eq!(r.to_string(), "3..7");
        assert!(FrameRange::new(5, 5).is_none());
        assert!(FrameRange::new(6, 5).is_none());
    }

    #[test]
    fn clamped_chunks_never_run_backwards() {
        assert_eq!(
            FrameRange::clamped(40, 50, 45),
            FrameRange { start: 40, end: 45 }
        );
        let past = FrameRange::clamped(50, 60, 45);
        assert!(past.is_empty() && past.start == 45);
    }
}
