//! The rigid-body values on the wire: a simulation (`RigidTrajectory`), style pairs
//! (`StylePairs`: source simulations and their drawn exemplars) and their analysis
//! (`RigidAnalysis`: the pairs with one quadratic D per exemplar). Each encodes
//! canonically (RON text of the simulations, raw floats of the drawings and D).

use std::any::Any;
use std::sync::Arc;

use inkgraph_graph::value::{CustomValue, DecodeError, Reader, Writer};
use inkgraph_graph::{custom_port, ValueType};
use inkgraph_raster::Raster;
use inkgraph_register::quadratic::Quadratic;
use inkgraph_rigid::analysis::{Analysed, Drawn};
use inkgraph_rigid::Trajectory;

/// Port type of [`RigidTrajectory`].
pub const TRAJECTORY: ValueType = ValueType("RigidTrajectory");
/// Port type of [`StylePairs`].
pub const PAIRS: ValueType = ValueType("StylePairs");
/// Port type of [`RigidAnalysis`].
pub const ANALYSIS: ValueType = ValueType("RigidAnalysis");

/// A simulation: the scene, per-frame states of every body, the contact events.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidTrajectory(pub Trajectory);
custom_port!(RigidTrajectory = TRAJECTORY);

/// Source simulations and drawn exemplars (each naming its source, frame and body).
#[derive(Debug, Clone, PartialEq)]
pub struct StylePairs {
    pub sources: Vec<Trajectory>,
    pub drawn: Vec<Drawn>,
}
custom_port!(StylePairs = PAIRS);

/// Style pairs with the registration of every exemplar (`analysed[i]` of `drawn[i]`).
#[derive(Debug, Clone, PartialEq)]
pub struct RigidAnalysis {
    pub pairs: StylePairs,
    pub analysed: Vec<Analysed>,
}
custom_port!(RigidAnalysis = ANALYSIS);

fn bad(m: &str) -> DecodeError {
    DecodeError::Invalid(format!("rigid: {m}"))
}

fn put_traj(w: &mut Writer, t: &Trajectory) {
    w.str(&t.to_ron());
}

fn get_traj(r: &mut Reader<'_>) -> Result<Trajectory, DecodeError> {
    Trajectory::from_ron(&r.str()?).map_err(|e| bad(&e.to_string()))
}

fn put_raster(w: &mut Writer, r: &Raster) {
    w.u64(r.width as u64);
    w.u64(r.height as u64);
    w.u64(r.channels as u64);
    w.f32s(&r.data);
}

fn get_raster(r: &mut Reader<'_>) -> Result<Raster, DecodeError> {
    let (w, h, c) = (r.u64()? as usize, r.u64()? as usize, r.u64()? as usize);
    let data = r.f32s()?;
    Raster::from_data("exemplar", w, h, c, data).map_err(|e| bad(&e.to_string()))
}

fn put_pairs(w: &mut Writer, p: &StylePairs) {
    w.u64(p.sources.len() as u64);
    p.sources.iter().for_each(|t| put_traj(w, t));
    w.u64(p.drawn.len() as u64);
    for d in &p.drawn {
        [d.source, d.frame, d.body]
            .iter()
            .for_each(|&x| w.u64(x as u64));
        put_raster(w, &d.image);
        w.u8(d.textured.is_some() as u8);
        if let Some(t) = &d.textured {
            put_raster(w, t);
        }
    }
}

fn get_pairs(r: &mut Reader<'_>) -> Result<StylePairs, DecodeError> {
    let n = r.len(8)?;
    let sources = (0..n).map(|_| get_traj(r)).collect::<Result<Vec<_>, _>>()?;
    let m = r.len(8)?;
    let mut drawn = Vec::with_capacity(m);
    for _ in 0..m {
        let (source, frame, body) = (r.u64()? as usize, r.u64()? as usize, r.u64()? as usize);
        if source >= sources.len() {
            return Err(bad("exemplar names a missing source"));
        }
        let image = get_raster(r)?;
        let textured = if r.u8()? == 1 {
            Some(get_raster(r)?)
        } else {
            None
        };
        drawn.push(Drawn {
            source,
            frame,
            body,
            image,
            textured,
        });
    }
    Ok(StylePairs { sources, drawn })
}

fn put_q(w: &mut Writer, q: &Quadratic) {
    q.d.iter().flatten().for_each(|&x| w.f64(x));
}

fn get_q(r: &mut Reader<'_>) -> Result<Quadratic, DecodeError> {
    let mut d = [[0.0; 6]; 2];
    for v in d.iter_mut().flatten() {
        *v = r.f64()?;
    }
    Ok(Quadratic { d })
}

macro_rules! custom {
    ($t:ty, $ty:expr, |$s:ident, $w:ident| $enc:block, $size:expr) => {
        impl CustomValue for $t {
            fn type_name(&self) -> &'static str {
                $ty.0
            }
            fn encode(&self, $w: &mut Writer) {
                let $s = self;
                $enc
            }
            fn byte_size(&self) -> usize {
                let $s = self;
                $size
            }
            fn as_any(&self) -> &dyn Any {
                self
            }
        }
    };
}

fn pairs_size(p: &StylePairs) -> usize {
    p.drawn
        .iter()
        .map(|d| 4 * d.image.data.len())
        .sum::<usize>()
        + 4096 * p.sources.len()
}

custom!(
    RigidTrajectory,
    TRAJECTORY,
    |s, w| { put_traj(w, &s.0) },
    64 * s.0.frames() * s.0.bodies().max(1)
);
custom!(StylePairs, PAIRS, |s, w| { put_pairs(w, s) }, pairs_size(s));
custom!(
    RigidAnalysis,
    ANALYSIS,
    |s, w| {
        put_pairs(w, &s.pairs);
        w.u64(s.analysed.len() as u64);
        for a in &s.analysed {
            [a.source, a.frame, a.body]
                .iter()
                .for_each(|&x| w.u64(x as u64));
            put_q(w, &a.d_pix);
            put_q(w, &a.d);
        }
    },
    pairs_size(&s.pairs) + 224 * s.analysed.len()
);

pub fn decode_trajectory(r: &mut Reader<'_>) -> Result<Arc<dyn CustomValue>, DecodeError> {
    Ok(Arc::new(RigidTrajectory(get_traj(r)?)))
}

pub fn decode_pairs(r: &mut Reader<'_>) -> Result<Arc<dyn CustomValue>, DecodeError> {
    Ok(Arc::new(get_pairs(r)?))
}

pub fn decode_analysis(r: &mut Reader<'_>) -> Result<Arc<dyn CustomValue>, DecodeError> {
    let pairs = get_pairs(r)?;
    let n = r.len(24)?;
    let mut analysed = Vec::with_capacity(n);
    for _ in 0..n {
        let (source, frame, body) = (r.u64()? as usize, r.u64()? as usize, r.u64()? as usize);
        analysed.push(Analysed {
            source,
            frame,
            body,
            d_pix: get_q(r)?,
            d: get_q(r)?,
        });
    }
    if analysed.len() != pairs.drawn.len() {
        return Err(bad("one analysis per exemplar"));
    }
    Ok(Arc::new(RigidAnalysis { pairs, analysed }))
}
