//! `rigid.synthesize`: the target sequence in the exemplars' style.

use inkgraph_graph::{node, FrameSeq, NodeError};
use inkgraph_rigid::matching::MatchParams;
use inkgraph_rigid::subseq::Lambdas;
use inkgraph_rigid::synth::{synthesize as run_synth, Database, SynthParams};

use super::{write_frames, RigidAnalysis, RigidTrajectory, CITE_SYNTH};

node! {
    /// Synthesizes the target simulation in the style of the analysed exemplars (thesis
    /// ch. 5 §5.2, §6): per body and sub-sequence the K nearest source sub-sequences by
    /// Diff = λ_vel·Vel + λ_dir·Dir + λ_rot·Rot after arc-length resampling to N samples
    /// (λ_rot = 0 for circles, ⊖ symmetry-aware for boxes), under augmentation (the
    /// target's rotations, scales, a vertical-axis flip); per frame the polar blend of
    /// their D with weights ∝ 1/Diff, damped by ξ = Σv_s/Σv_t (at most `xi_max`; a target
    /// at rest is not damped), stitched across overlaps (w = τ/M), shifted along the
    /// obstacle normal at contacts; then the K exemplars carried through D̂, registered
    /// pairwise (dense) and n-way morphed with the same weights. Bodies are composited in
    /// scene order (later on top).
    pub mod synthesize = "rigid.synthesize", cites CITE_SYNTH;
    params {
        /// Neighbours K.
        k: usize = 3, min = 1, max = 16;
        /// Samples N of the arc-length resampled sub-sequences.
        n: usize = 20, min = 2, max = 1000;
        /// λ_vel.
        lambda_vel: f64 = 1.0, min = 0.0;
        /// λ_dir.
        lambda_dir: f64 = 1.0, min = 0.0;
        /// λ_rot.
        lambda_rot: f64 = 50.0, min = 0.0;
        /// Pixels per velocity unit in Vel (the paper's Box2D metres).
        vel_unit: f64 = 100.0, min = 1e-6;
        /// Augment the sources (target rotations, scales, flip).
        augment: bool = true;
        /// Flip about the vertical axis (with `augment`).
        flip: bool = true;
        /// Scales ρ (with `augment`).
        scales: Vec<f64> = vec![0.2, 0.4, 0.6, 0.8, 1.0];
        /// Damp D̂ towards the identity by ξ.
        damping: bool = true;
        /// Largest ξ.
        xi_max: f64 = 1.0, min = 0.0, max = 10.0;
        /// Shift contact frames along the obstacle normal.
        contact: bool = true;
        /// Add the residual R (dense registration + n-way morph); off: D only.
        residual: bool = true;
        /// Line width of the D-only drawing (px).
        line_width: f64 = 2.5, min = 0.5, max = 20.0;
    }
    inputs {
        /// The analysed style pairs.
        analysis: RigidAnalysis,
        /// The target simulation.
        target: RigidTrajectory,
    }
    outputs {
        /// The stylized frames: D + R (D only when `residual` is off).
        frames: FrameSeq,
        /// D only: the proxy deformed by D̂.
        d_only: FrameSeq,
        /// Per frame and body: the neighbours (source, sub-sequence, augmentation, Diff, weight, ξ, exemplar frame) and the contact shift.
        table: serde_json::Value,
    }
    run(ctx, p, inp) {
        let a = inp.analysis;
        let first = a.pairs.drawn.first().ok_or_else(|| NodeError::input("analysis", "no exemplar"))?;
        let size = [first.image.width, first.image.height];
        if let Some((i, d)) = a.pairs.drawn.iter().enumerate().find(|(_, d)| [d.image.width, d.image.height] != size) {
            return Err(NodeError::input("analysis", format!("exemplar {i} (source {}, frame {}) is {}×{}, the first is {}×{}", d.source, d.frame, d.image.width, d.image.height, size[0], size[1])));
        }
        if p.scales.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(NodeError::param("scales", "every scale must be > 0"));
        }
        let sp = SynthParams {
            matching: MatchParams {
                k: p.k, n: p.n,
                lambdas: Lambdas { vel: p.lambda_vel, dir: p.lambda_dir, rot: p.lambda_rot, vel_unit: p.vel_unit },
                xi_max: p.xi_max, damping: p.damping,
            },
            augment: p.augment, scales: p.scales.clone(), flip: p.flip, contact: p.contact,
            residual: p.residual, line_width: p.line_width, ..SynthParams::default()
        };
        let db = Database { sources: &a.pairs.sources, drawn: &a.pairs.drawn, analysed: &a.analysed };
        let out = run_synth(&inp.target.0, &db, size, &sp).map_err(|e| NodeError::other(e.to_string()))?;
        let frames = if p.residual { &out.d_r } else { &out.d_only };
        Ok(Outputs {
            frames: write_frames(ctx, frames)?,
            d_only: write_frames(ctx, &out.d_only)?,
            table: serde_json::to_value(&out.rows).map_err(|e| NodeError::other(e.to_string()))?,
        })
    }
}
