//! Kernel errors as node errors: the kernel's argument names become the node's port
//! and param names, so every error names the port (or param) at fault.

use inkgraph_graph::NodeError;
use inkgraph_raster::RasterError;
use inkgraph_register::RegisterError;

/// How a node names the kernel's arguments: `(kernel name, node name)` pairs, and which
/// node names are params (the rest are ports).
pub(crate) struct Names<'a> {
    pub renames: &'a [(String, String)],
    pub params: &'a [&'a str],
}

impl Names<'_> {
    fn rename<'s>(&'s self, kernel: &'s str) -> &'s str {
        self.renames
            .iter()
            .find(|(k, _)| k == kernel)
            .map_or(kernel, |(_, n)| n.as_str())
    }

    /// `text` with every whole kernel name replaced by the node's (a name is a run of
    /// letters, digits, `_`, `.`, `[` and `]`).
    fn rewrite(&self, text: &str) -> String {
        let is_name = |c: char| c.is_ascii_alphanumeric() || "_.[]".contains(c);
        let mut out = String::with_capacity(text.len());
        let mut word = String::new();
        for c in text.chars().chain(std::iter::once('\0')) {
            if is_name(c) {
                word.push(c);
                continue;
            }
            out.push_str(self.rename(&word));
            word.clear();
            if c != '\0' {
                out.push(c);
            }
        }
        out
    }
}

/// The argument an error is about (for a size mismatch, the second of the two).
fn subject(e: &RegisterError) -> Option<&str> {
    use RegisterError as E;
    Some(match e {
        E::Raster(r) => match r {
            RasterError::Shape { input, .. } | RasterError::NonFinite { input, .. } => input,
            RasterError::SizeMismatch { b, .. } | RasterError::ChannelMismatch { b, .. } => b,
        },
        E::EmptyMask { input }
        | E::Field { input, .. }
        | E::Weights { input, .. }
        | E::Mesh { input, .. }
        | E::DegenerateTriangle { input, .. }
        | E::InvertedTriangle { input, .. }
        | E::Invalid { input, .. }
        | E::LatticeSpacing { input, .. }
        | E::QuadraticFit { input, .. }
        | E::SingularAffine { input, .. }
        | E::RotationMeanUndefined { input }
        | E::PointOutsideLattice { input, .. } => input,
        E::Param { param, .. } => param,
        E::Solver { .. } => return None,
    })
}

/// A kernel error told in the node's names: displays the rewritten message and
/// keeps the kernel's error, typed, for `downcast_ref` (its own sources follow it
/// in an error chain).
#[derive(Debug)]
pub(crate) struct InNodeNames {
    pub message: String,
    pub kernel: RegisterError,
}

impl std::fmt::Display for InNodeNames {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for InNodeNames {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        // The kernel's own text is the message, renamed; its causes follow.
        std::error::Error::source(&self.kernel)
    }
}

/// The node error for a kernel error: a port error or a param error under the node's
/// names, the message rewritten in those names, the kernel error kept as the source.
pub(crate) fn node_err(e: RegisterError, names: &Names) -> NodeError {
    let message = names.rewrite(&e.to_string());
    let renamed = subject(&e).map(|s| names.rewrite(s));
    let source = InNodeNames { message, kernel: e };
    let Some(renamed) = renamed else {
        return NodeError::other(source);
    };
    // A list element (`sources[1]`) is reported on its port (`sources`).
    let base = renamed.split(['[', '.']).next().unwrap_or(&renamed);
    if names.params.contains(&base) {
        NodeError::param(base, source)
    } else {
        NodeError::input(&renamed, source)
    }
}

/// `(kernel name, node name)` pairs from string literals.
pub(crate) fn pairs(list: &[(&str, &str)]) -> Vec<(String, String)> {
    list.iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_rewritten_whole_and_routed_to_ports_or_params() {
        let renames = pairs(&[("layers[1].mask", "masks[1]"), ("fixed", "target")]);
        let names = Names {
            renames: &renames,
            params: &["spacing"],
        };
        let e = RegisterError::EmptyMask {
            input: "layers[1].mask".into(),
        };
        match node_err(e, &names) {
            NodeError::Input { port, source } => {
                assert_eq!(port, "masks[1]");
                let message = source.to_string();
                assert!(
                    message.starts_with("masks[1]: the mask is empty"),
                    "{message}"
                );
                // The kernel's error is kept, typed, in its own names.
                let kept = source.downcast_ref::<InNodeNames>().map(|s| &s.kernel);
                assert!(
                    matches!(kept, Some(RegisterError::EmptyMask { input }) if input == "layers[1].mask"),
                    "{kept:?}"
                );
            }
            e => panic!("{e:?}"),
        }
        let e = RegisterError::Raster(RasterError::SizeMismatch {
            a: "fixed".into(),
            aw: 4,
            ah: 4,
            b: "moving".into(),
            bw: 2,
            bh: 2,
        });
        match node_err(e, &names) {
            NodeError::Input { port, source } => {
                let message = source.to_string();
                assert_eq!(port, "moving");
                assert!(message.starts_with("target is 4x4 but moving"), "{message}");
            }
            e => panic!("{e:?}"),
        }
        let e = RegisterError::LatticeSpacing {
            input: "spacing".into(),
            spacing: 40,
            width: 30,
            height: 20,
            min_side: 20,
        };
        assert!(
            matches!(node_err(e, &names), NodeError::Param { param, .. } if param == "spacing")
        );
    }
}
