//! `rigid.generate_style`: the artist model with ground truth.

use inkgraph_graph::{choice, node, FrameSeq, NodeError, Purity};
use inkgraph_rigid::style::{draw_all, truth_frames, Style};

use super::{write_frames, RigidTrajectory, StylePairs, CITE};

choice! {
    /// A style preset; `custom` reads the style params.
    pub enum StylePreset {
        /// The style params as given.
        Custom = "custom",
        /// Little squash and stretch.
        Stiff = "stiff",
        /// Strong squash, stretch and bend.
        Rubbery = "rubbery",
    }
}

node! {
    /// An artist model with ground truth: stylizes every frame of the source simulations
    /// (squash along the contact normal scaled by the impact speed, stretch along the
    /// velocity, bend and twist, anticipation before contacts, a smooth outline wobble, a
    /// pencil line that boils from frame to frame) and writes them as style pairs; the
    /// target simulation stylized by the same model is the ground truth.
    pub mod generate_style = "rigid.generate_style", cites CITE, purity(Purity::Seeded);
    params {
        /// "custom" (the params below), "stiff" or "rubbery" (presets of the amplitudes).
        preset: StylePreset = StylePreset::Custom;
        /// Squash along the contact normal at an impact of `v_ref`.
        squash: f64 = 0.3, min = 0.0, max = 0.7;
        /// Stretch along the velocity in flight at `v_ref`.
        stretch: f64 = 0.12, min = 0.0, max = 1.0;
        /// Stretch along the normal before a contact.
        anticipation: f64 = 0.08, min = 0.0, max = 1.0;
        /// Bend at an impact.
        bend: f64 = 0.12, min = 0.0, max = 1.0;
        /// Twist per rad/s of spin (≤ 0.15 in all).
        twist: f64 = 0.02, min = 0.0, max = 1.0;
        /// Reference speed (px/s of the scene).
        v_ref: f64 = 400.0, min = 1.0;
        /// Frames over which an impact relaxes.
        decay: f64 = 2.0, min = 0.1, max = 100.0;
        /// Outline wobble (fraction of the body's size).
        wobble: f64 = 0.025, min = 0.0, max = 0.2;
        /// Lobes of the wobble.
        lobes: usize = 5, min = 1, max = 64;
        /// Pencil width (px).
        pencil: f64 = 2.5, min = 0.5, max = 20.0;
        /// Seed of the pencil grain and the wobble phase.
        seed: u64 = 1;
        /// Width of the drawings in pixels.
        size: usize = 256, min = 16, max = 4096;
    }
    inputs {
        /// The source simulations to stylize (the style pairs' sources).
        sources: Vec<RigidTrajectory>,
        /// The held-out target, stylized as the ground truth (none: `truth` is one blank frame).
        target: Option<RigidTrajectory>,
    }
    outputs {
        /// Source simulations and every frame of every body drawn.
        pairs: StylePairs,
        /// The target stylized by the same model (composited bodies).
        truth: FrameSeq,
        /// The target's true D per frame and body (normalized frame).
        truth_d: serde_json::Value,
    }
    run(ctx, p, inp) {
        let base = Style {
            squash: p.squash, stretch: p.stretch, anticipation: p.anticipation, bend: p.bend,
            twist: p.twist, v_ref: p.v_ref, decay: p.decay, wobble: p.wobble,
            lobes: p.lobes as u32, pencil: p.pencil, seed: p.seed,
        };
        let style = match p.preset {
            StylePreset::Custom => base,
            StylePreset::Stiff => Style { seed: p.seed, ..Style::stiff() },
            StylePreset::Rubbery => Style { seed: p.seed, ..Style::rubbery() },
        };
        let size_of = |t: &inkgraph_rigid::Trajectory| {
            [p.size, (p.size as f64 * t.scene.size[1] as f64 / t.scene.size[0] as f64).round().max(1.0) as usize]
        };
        let mut sources = Vec::new();
        let mut drawn = Vec::new();
        for (i, s) in inp.sources.iter().enumerate() {
            ctx.check_cancel()?;
            drawn.extend(draw_all(&s.0, i, &style, size_of(&s.0)));
            sources.push(s.0.clone());
        }
        let (truth, ds) = match inp.target {
            Some(t) => truth_frames(&t.0, &style, size_of(&t.0)),
            // A frame sequence holds at least one frame: one blank page.
            None => (vec![inkgraph_raster::Raster::filled(p.size, p.size, &[1.0])], Vec::new()),
        };
        let truth_d: Vec<Vec<[[f64; 6]; 2]>> = ds.iter().map(|f| f.iter().map(|q| q.d).collect()).collect();
        Ok(Outputs {
            pairs: StylePairs { sources, drawn },
            truth: write_frames(ctx, &truth)?,
            truth_d: serde_json::to_value(truth_d).map_err(|e| NodeError::other(e.to_string()))?,
        })
    }
}
