//! The regularization phase (Sýkora et al. 2009 §3.3, after the shape matching of Müller
//! et al. 2005 §3.3): every lattice square is fitted the rigid transform that best maps its
//! rest corners onto their pushed positions, and each control point moves to the mean of
//! where the squares it belongs to put it. Repeating it makes the lattice stiffer.

use super::lattice::Lattice;

/// A weighted point constraint inside one square: `rest` should map to `goal` (pins,
/// junctions of the layered model).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellPin {
    pub cell: usize,
    pub rest: [f64; 2],
    pub goal: [f64; 2],
    pub weight: f64,
}

/// A 2×2 symmetric positive semi-definite metric on residuals.
pub type Metric = [[f64; 2]; 2];

/// A rest point, its goal and the metric its residual is measured in.
pub type MetricPair = ([f64; 2], [f64; 2], Metric);

/// The rigid transform `x ↦ R_θ (x − pc) + qc` minimizing `Σ w |R (p − pc) − (q − qc)|²`
/// over weighted pairs (closed form in 2D: `θ = atan2(Σ w q̂·p̂⊥, Σ w q̂·p̂)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rigid {
    pub angle: f64,
    pub pc: [f64; 2],
    pub qc: [f64; 2],
}

impl Rigid {
    pub fn fit(pairs: impl Iterator<Item = ([f64; 2], [f64; 2], f64)> + Clone) -> Rigid {
        let (mut ws, mut pc, mut qc) = (0.0, [0.0; 2], [0.0; 2]);
        for (p, q, w) in pairs.clone() {
            ws += w;
            pc = [pc[0] + w * p[0], pc[1] + w * p[1]];
            qc = [qc[0] + w * q[0], qc[1] + w * q[1]];
        }
        pc = [pc[0] / ws, pc[1] / ws];
        qc = [qc[0] / ws, qc[1] / ws];
        let (mut a, mut b) = (0.0, 0.0);
        for (p, q, w) in pairs {
            let (px, py) = (p[0] - pc[0], p[1] - pc[1]);
            let (qx, qy) = (q[0] - qc[0], q[1] - qc[1]);
            a += w * (qx * px + qy * py);
            b += w * (-qx * py + qy * px);
        }
        Rigid {
            angle: b.atan2(a),
            pc,
            qc,
        }
    }

    /// The rigid transform minimizing `Σ (R p̂ᵢ + t − qᵢ)ᵀ Mᵢ (R p̂ᵢ + t − qᵢ)` with a 2×2
    /// metric per pair (a point on a line constrains its normal only): three Gauss–Newton
    /// steps in `(θ, t)` from the closed-form fit weighted by `tr Mᵢ`.
    pub fn fit_metric(pairs: &[MetricPair]) -> Rigid {
        let mut r = Rigid::fit(pairs.iter().map(|&(p, q, m)| (p, q, m[0][0] + m[1][1])));
        for _ in 0..3 {
            let (s, c) = r.angle.sin_cos();
            let mut h = [[0.0f64; 3]; 3];
            let mut g = [0.0f64; 3];
            for &(p, q, m) in pairs {
                let (x, y) = (p[0] - r.pc[0], p[1] - r.pc[1]);
                let f = [r.qc[0] + c * x - s * y, r.qc[1] + s * x + c * y];
                let e = [f[0] - q[0], f[1] - q[1]];
                // Columns of the 2×3 Jacobian: ∂/∂θ, ∂/∂t_x, ∂/∂t_y.
                let cols = [[-s * x - c * y, c * x - s * y], [1.0, 0.0], [0.0, 1.0]];
                let me = [
                    m[0][0] * e[0] + m[0][1] * e[1],
                    m[1][0] * e[0] + m[1][1] * e[1],
                ];
                for a in 0..3 {
                    let ma = [
                        m[0][0] * cols[a][0] + m[0][1] * cols[a][1],
                        m[1][0] * cols[a][0] + m[1][1] * cols[a][1],
                    ];
                    g[a] += cols[a][0] * me[0] + cols[a][1] * me[1];
                    for b in 0..3 {
                        h[b][a] += cols[b][0] * ma[0] + cols[b][1] * ma[1];
                    }
                }
            }
            let Some(d) = solve3(h, g) else { break };
            r.angle -= d[0];
            r.qc = [r.qc[0] - d[1], r.qc[1] - d[2]];
        }
        r
    }

    #[inline]
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        self.apply_sc(self.angle.sin_cos(), p)
    }

    /// [`Rigid::apply`] with `(sin, cos)` of the angle given.
    #[inline]
    fn apply_sc(&self, (s, c): (f64, f64), p: [f64; 2]) -> [f64; 2] {
        let (x, y) = (p[0] - self.pc[0], p[1] - self.pc[1]);
        [self.qc[0] + c * x - s * y, self.qc[1] + s * x + c * y]
    }
}

/// Solves the 3×3 system `h x = g` by Cramer's rule; `None` when (nearly) singular.
fn solve3(h: [[f64; 3]; 3], g: [f64; 3]) -> Option<[f64; 3]> {
    let det3 = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det3(h);
    let scale = h[0][0].abs().max(h[1][1].abs()).max(h[2][2].abs());
    if d.abs() <= 1e-12 * scale * scale * scale || !d.is_finite() {
        return None;
    }
    let mut x = [0.0; 3];
    for (k, xk) in x.iter_mut().enumerate() {
        let mut m = h;
        for r in 0..3 {
            m[r][k] = g[r];
        }
        *xk = det3(m) / d;
    }
    Some(x)
}

/// `rounds` rounds of per-square rigid fits and averaging, starting from `goal`. In the
/// first round each corner's residual is measured in its metric `metrics[i]` (which
/// directions its push can be trusted in); later rounds fit the averaged positions with
/// unit weights. `pins` are sorted by cell.
/// Returns the new positions and the last round's angle per square.
pub fn regularize(
    lat: &Lattice,
    goal: &[[f64; 2]],
    metrics: &[[[f64; 2]; 2]],
    pins: &[CellPin],
    rounds: usize,
) -> (Vec<[f64; 2]>, Vec<f64>) {
    let mut x = goal.to_vec();
    let mut angles = vec![0.0; lat.cells.len()];
    for round in 0..rounds.max(1) {
        // Sequential: a square's fit costs well under a microsecond, less than waking the
        // thread pool (which, on a loaded machine, waits for a descheduled worker).
        let fits: Vec<Rigid> = lat
            .cells
            .iter()
            .enumerate()
            .map(|(ci, ids)| {
                let lo = pins.partition_point(|p| p.cell < ci);
                let hi = pins.partition_point(|p| p.cell <= ci);
                let extra = pins[lo..hi].iter().map(|p| (p.rest, p.goal, p.weight));
                if round == 0 {
                    let iso = |w: f64| [[w, 0.0], [0.0, w]];
                    let pairs: Vec<_> = ids
                        .iter()
                        .map(|&i| (lat.rest[i], x[i], metrics[i]))
                        .chain(extra.map(|(p, q, w)| (p, q, iso(w))))
                        .collect();
                    Rigid::fit_metric(&pairs)
                } else {
                    let corners = ids.iter().map(|&i| (lat.rest[i], x[i], 1.0));
                    Rigid::fit(corners.chain(extra))
                }
            })
            .collect();
        // Each square's rotation once (`Rigid::apply` would take it at every corner).
        let sc: Vec<(f64, f64)> = fits.iter().map(|f| f.angle.sin_cos()).collect();
        x = lat
            .point_cells
            .iter()
            .enumerate()
            .map(|(i, cells)| {
                let mut s = [0.0; 2];
                for &c in cells {
                    let q = fits[c].apply_sc(sc[c], lat.rest[i]);
                    s = [s[0] + q[0], s[1] + q[1]];
                }
                let n = cells.len() as f64;
                [s[0] / n, s[1] / n]
            })
            .collect();
        for (a, f) in angles.iter_mut().zip(&fits) {
            *a = f.angle;
        }
    }
    (x, angles)
}

/// The rotation of each control point's neighbourhood: the circular mean of its squares'
/// angles, as a 2×2 frame for block matching.
pub fn point_frames(lat: &Lattice, angles: &[f64]) -> Vec<[[f64; 2]; 2]> {
    lat.point_cells
        .iter()
        .map(|cells| {
            let (mut s, mut c) = (0.0, 0.0);
            for &k in cells {
                s += angles[k].sin();
                c += angles[k].cos();
            }
            let a = s.atan2(c);
            let (s, c) = a.sin_cos();
            [[c, -s], [s, c]]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use inkgraph_raster::Raster;

    #[test]
    fn rigid_fit_recovers_a_rigid_motion_and_regularization_keeps_it() {
        let m = Raster::filled(40, 30, &[1.0]);
        let lat = Lattice::over_mask(&m, 8, "mask").unwrap();
        let r = Rigid {
            angle: 0.7,
            pc: [20.0, 15.0],
            qc: [26.0, 11.0],
        };
        let moved: Vec<_> = lat.rest.iter().map(|&p| r.apply(p)).collect();
        let f = Rigid::fit(lat.rest.iter().zip(&moved).map(|(&p, &q)| (p, q, 1.0)));
        assert!((f.angle - 0.7).abs() < 1e-12);
        let (x, ang) = regularize(
            &lat,
            &moved,
            &vec![[[1.0, 0.0], [0.0, 1.0]]; moved.len()],
            &[],
            3,
        );
        for (a, b) in x.iter().zip(&moved) {
            assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9);
        }
        assert!(ang.iter().all(|a| (a - 0.7).abs() < 1e-12));
    }

    #[test]
    fn regularization_removes_a_single_outlier_push() {
        let m = Raster::filled(40, 40, &[1.0]);
        let lat = Lattice::over_mask(&m, 8, "mask").unwrap();
        let mut goal = lat.rest.clone();
        let k = lat.point_cells.iter().position(|c| c.len() == 4).unwrap();
        goal[k][0] += 6.0;
        let (x, _) = regularize(
            &lat,
            &goal,
            &vec![[[1.0, 0.0], [0.0, 1.0]]; goal.len()],
            &[],
            10,
        );
        assert!((x[k][0] - lat.rest[k][0]).abs() < 3.0);
    }
}
