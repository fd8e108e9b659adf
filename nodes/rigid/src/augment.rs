//! Data augmentation of the source analogies (thesis ch. 5 §5.2): rotations γ found in
//! the target, scales ρ, a flip about the vertical axis. A source sub-sequence seen
//! through an augmentation has its velocities mapped by `ρ·G` (`G = R_γ F`), its
//! directions by `G`, its rotations α mirrored by the flip, and its deformations `D`
//! (in the body's normalized frame) conjugated, `D_G(u) = G·D(G⁻¹u)`.

use inkgraph_register::quadratic::Quadratic;

use crate::geom::{wrap, P};
use crate::style::fit_map;
use crate::subseq::Descriptor;
use crate::trajectory::Trajectory;

/// One augmentation: rotation γ (rad), scale ρ, flip about the vertical axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Augment {
    pub gamma: f64,
    pub rho: f64,
    pub flip: bool,
}

impl Augment {
    /// No change.
    pub const IDENTITY: Augment = Augment {
        gamma: 0.0,
        rho: 1.0,
        flip: false,
    };

    /// `G = R_γ F` (F mirrors x when flipping).
    pub fn linear(&self) -> [[f64; 2]; 2] {
        let (s, c) = self.gamma.sin_cos();
        let f = if self.flip { -1.0 } else { 1.0 };
        [[c * f, -s], [s * f, c]]
    }

    /// `G⁻¹`.
    pub fn inverse_linear(&self) -> [[f64; 2]; 2] {
        let g = self.linear();
        let det = g[0][0] * g[1][1] - g[0][1] * g[1][0];
        [
            [g[1][1] / det, -g[0][1] / det],
            [-g[1][0] / det, g[0][0] / det],
        ]
    }

    /// A vector through `G`.
    pub fn vector(&self, v: P) -> P {
        mul(self.linear(), v)
    }

    /// An angle (direction or body angle) through `G`.
    pub fn angle(&self, a: f64) -> f64 {
        wrap(
            self.gamma
                + if self.flip {
                    std::f64::consts::PI - a
                } else {
                    a
                },
        )
    }

    /// A body's absolute angle through `G` (a mirrored body turns the other way).
    pub fn body_angle(&self, a: f64) -> f64 {
        wrap(self.gamma + if self.flip { -a } else { a })
    }

    /// The descriptor seen through the augmentation.
    pub fn descriptor(&self, d: &Descriptor) -> Descriptor {
        Descriptor {
            vel: d
                .vel
                .iter()
                .map(|v| {
                    let w = self.vector(*v);
                    [w[0] * self.rho, w[1] * self.rho]
                })
                .collect(),
            dir: d.dir.iter().map(|a| self.angle(*a)).collect(),
            rot: d
                .rot
                .iter()
                .map(|a| {
                    if self.flip {
                        wrap(-a - std::f64::consts::PI)
                    } else {
                        *a
                    }
                })
                .collect(),
            mean_speed: d.mean_speed * self.rho,
        }
    }

    /// `D_G(u) = G·D(G⁻¹u)` (exact: a quadratic composed with linear maps).
    pub fn deformation(&self, d: &Quadratic) -> Quadratic {
        if *self == Augment::IDENTITY || (self.gamma == 0.0 && !self.flip) {
            return *d;
        }
        let (g, gi) = (self.linear(), self.inverse_linear());
        fit_map(|u| mul(g, d.apply(mul(gi, u))))
    }
}

fn mul(m: [[f64; 2]; 2], p: P) -> P {
    [
        m[0][0] * p[0] + m[0][1] * p[1],
        m[1][0] * p[0] + m[1][1] * p[1],
    ]
}

/// The rotations γ the target needs: for every target contact, the turn from the
/// sources' ground normal (0, −1) to the event's normal, rounded to 1°, plus 0.
pub fn target_rotations(target: &Trajectory) -> Vec<f64> {
    let mut deg: Vec<i64> = vec![0];
    for e in &target.events {
        let a = wrap(e.normal[1].atan2(e.normal[0]) + std::f64::consts::FRAC_PI_2);
        deg.push(a.to_degrees().round() as i64);
    }
    deg.sort_unstable();
    deg.dedup();
    deg.into_iter().map(|d| (d as f64).to_radians()).collect()
}

/// Every augmentation: the target's rotations × `scales` × (no flip, flip if `flip`).
pub fn augmentations(target: &Trajectory, scales: &[f64], flip: bool) -> Vec<Augment> {
    let mut out = Vec::new();
    for gamma in target_rotations(target) {
        for &rho in scales {
            for f in [false, true] {
                if !f || flip {
                    out.push(Augment {
                        gamma,
                        rho,
                        flip: f,
                    });
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deformation_conjugation_is_exact_and_invertible() {
        let d = fit_map(|u| {
            [
                1.2 * u[0] + 0.1 * u[1] * u[1],
                0.8 * u[1] + 0.05 * u[0] * u[1] + 0.02,
            ]
        });
        let a = Augment {
            gamma: 0.7,
            rho: 0.5,
            flip: true,
        };
        let da = a.deformation(&d);
        for u in [[0.3, -0.4], [-0.9, 0.2], [0.0, 0.0]] {
            let lhs = da.apply(a.vector(u));
            let rhs = a.vector(d.apply(u));
            assert!((lhs[0] - rhs[0]).abs() < 1e-9 && (lhs[1] - rhs[1]).abs() < 1e-9);
        }
    }

    #[test]
    fn flip_mirrors_directions() {
        let a = Augment {
            gamma: 0.0,
            rho: 1.0,
            flip: true,
        };
        let v = [3.0, 4.0];
        let w = a.vector(v);
        assert_eq!(w, [-3.0, 4.0]);
        assert!((a.angle(v[1].atan2(v[0])) - w[1].atan2(w[0])).abs() < 1e-12);
    }
}
