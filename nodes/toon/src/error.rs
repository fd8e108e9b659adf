use thiserror::Error;

/// Why a ToonSynth kernel refused its input. Positions are 1-based `line:col` in the
/// named source; joints and frames are named by the caller's names.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ToonError {
    /// A BVH file does not parse.
    #[error("{source_name}:{line}:{col}: {detail}")]
    Bvh {
        source_name: String,
        line: usize,
        col: usize,
        detail: String,
    },
    /// A RON or YAML input (joint map, puppet, drawn skeleton) does not parse, or names a
    /// joint the skeleton lacks.
    #[error("{source_name}:{line}:{col}: {detail}")]
    Text {
        source_name: String,
        line: usize,
        col: usize,
        detail: String,
    },
    /// Two skeletons that must share one topology do not.
    #[error("skeletons differ in topology: {detail}")]
    Topology { detail: String },
    /// A frame index, count or time is out of range.
    #[error("{input}: {detail}")]
    Frames { input: String, detail: String },
    /// A parameter is out of range (non-finite, zero scale, ...).
    #[error("{param}: {detail}")]
    Param { param: String, detail: String },
}
