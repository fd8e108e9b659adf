//! The cubic B-spline free-form deformation of Glocker et al. 2008 (their deformation
//! model on the registration grid, after Rueckert et al. 1999): a control grid of spacing `s` whose displacements
//! `c_ij` give the dense field `u(x) = Σ_ij B(x/s − i) B(y/s − j) c_ij`, and the
//! projection of per-pixel costs onto the control points with the same weights (their
//! approximated data term `g_p(l) = Σ_x η(|x − p|) ρ(x, l)`).

/// The uniform cubic B-spline basis at `t ∈ [0, 1)`: the weights of the control points
/// at offsets −1, 0, 1, 2 from the cell.
#[inline]
pub(crate) fn basis(t: f32) -> [f32; 4] {
    let (t2, t3) = (t * t, t * t * t);
    let u = 1.0 - t;
    [
        u * u * u / 6.0,
        (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
        (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
        t3 / 6.0,
    ]
}

/// One axis of the grid: for each pixel, its first control index and four weights.
#[derive(Debug, Clone)]
pub(crate) struct Axis {
    pub nodes: usize,
    pub first: Vec<usize>,
    pub weights: Vec<[f32; 4]>,
}

impl Axis {
    /// Control points `k = 0..nodes` sit at `(k − 1)·spacing`, so pixel `x` in cell
    /// `⌊x/s⌋` uses points `⌊x/s⌋ .. ⌊x/s⌋ + 3`.
    pub fn new(pixels: usize, spacing: usize) -> Self {
        let s = spacing as f32;
        let nodes = (pixels.saturating_sub(1)) / spacing + 4;
        let mut first = Vec::with_capacity(pixels);
        let mut weights = Vec::with_capacity(pixels);
        for x in 0..pixels {
            let cell = x / spacing;
            first.push(cell);
            weights.push(basis((x as f32 - cell as f32 * s) / s));
        }
        Axis {
            nodes,
            first,
            weights,
        }
    }
}

/// A control grid over a `width × height` image.
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    pub x: Axis,
    pub y: Axis,
}

impl Grid {
    pub fn new(width: usize, height: usize, spacing: usize) -> Self {
        Grid {
            x: Axis::new(width, spacing),
            y: Axis::new(height, spacing),
        }
    }

    pub fn nodes(&self) -> usize {
        self.x.nodes * self.y.nodes
    }

    /// The dense field of control displacements `c` (node-major, row by row), added to
    /// `out` (`width · height`).
    pub fn add_field(&self, c: &[[f32; 2]], out: &mut [[f32; 2]]) {
        let (w, nx) = (self.x.first.len(), self.x.nodes);
        // rows[j][x]: control row j interpolated along x.
        let mut rows = vec![[0.0f32; 2]; self.y.nodes * w];
        for j in 0..self.y.nodes {
            for x in 0..w {
                let (f, b) = (self.x.first[x], self.x.weights[x]);
                let mut v = [0.0f32; 2];
                for (a, wa) in b.iter().enumerate() {
                    let p = c[j * nx + f + a];
                    v[0] += wa * p[0];
                    v[1] += wa * p[1];
                }
                rows[j * w + x] = v;
            }
        }
        for (y, row) in out.chunks_exact_mut(w).enumerate() {
            let (f, b) = (self.y.first[y], self.y.weights[y]);
            for (x, o) in row.iter_mut().enumerate() {
                for (k, wk) in b.iter().enumerate() {
                    let v = rows[(f + k) * w + x];
                    o[0] += wk * v[0];
                    o[1] += wk * v[1];
                }
            }
        }
    }

    /// `Σ_x B_i(x) B_j(y) cost(x, y)` for every control point (the transpose of
    /// [`Grid::add_field`]), into `out` (`nodes`). `tmp` holds `height · nx` values.
    #[cfg(test)]
    pub fn project(&self, cost: &[f32], tmp: &mut Vec<f32>, out: &mut [f32]) {
        let w = self.x.first.len();
        let mut row_buf = Vec::new();
        self.project_rows(
            |y, row| row.copy_from_slice(&cost[y * w..(y + 1) * w]),
            &mut row_buf,
            tmp,
            out,
        );
    }

    /// [`Grid::project`] of a cost image produced row by row: `row(y, buf)` fills row
    /// `y` (`width` values), so the whole image is never stored. The same sums, in the
    /// same order.
    pub fn project_rows(
        &self,
        mut row: impl FnMut(usize, &mut [f32]),
        row_buf: &mut Vec<f32>,
        tmp: &mut Vec<f32>,
        out: &mut [f32],
    ) {
        let (w, nx) = (self.x.first.len(), self.x.nodes);
        tmp.clear();
        tmp.resize(self.y.first.len() * nx, 0.0);
        row_buf.resize(w, 0.0);
        for y in 0..self.y.first.len() {
            row(y, row_buf);
            let t = &mut tmp[y * nx..(y + 1) * nx];
            for (x, &v) in row_buf.iter().enumerate() {
                let (f, b) = (self.x.first[x], self.x.weights[x]);
                for (a, wa) in b.iter().enumerate() {
                    t[f + a] += wa * v;
                }
            }
        }
        out.iter_mut().for_each(|o| *o = 0.0);
        for y in 0..self.y.first.len() {
            let (f, b) = (self.y.first[y], self.y.weights[y]);
            let t = &tmp[y * nx..(y + 1) * nx];
            for (k, wk) in b.iter().enumerate() {
                let o = &mut out[(f + k) * nx..(f + k + 1) * nx];
                o.iter_mut().zip(t).for_each(|(o, v)| *o += wk * v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn basis_is_a_partition_of_unity_and_reproduces_lines() {
        for i in 0..20 {
            let t = i as f32 / 20.0;
            let b = basis(t);
            assert!((b.iter().sum::<f32>() - 1.0).abs() < 1e-6);
            // Σ_k B_k(t) (k − 1) = t: control points on a line give that line.
            let lin: f32 = b
                .iter()
                .enumerate()
                .map(|(k, w)| w * (k as f32 - 1.0))
                .sum();
            assert!((lin - t).abs() < 1e-6);
        }
    }

    #[test]
    fn a_linear_control_grid_gives_the_linear_field() {
        let g = Grid::new(37, 29, 8);
        let c: Vec<[f32; 2]> = (0..g.nodes())
            .map(|n| {
                let (i, j) = ((n % g.x.nodes) as f32 - 1.0, (n / g.x.nodes) as f32 - 1.0);
                [0.5 * i * 8.0 * 0.1, -0.2 * j * 8.0 * 0.1 + 3.0]
            })
            .collect();
        let mut f = vec![[0.0; 2]; 37 * 29];
        g.add_field(&c, &mut f);
        for y in 0..29 {
            for x in 0..37 {
                let v = f[y * 37 + x];
                assert!((v[0] - 0.05 * x as f32).abs() < 1e-4);
                assert!((v[1] - (3.0 - 0.02 * y as f32)).abs() < 1e-4);
            }
        }
    }

    proptest! {
        /// Projection is the transpose of interpolation: <P cost, c> = <cost, F c>.
        #[test]
        fn project_is_the_adjoint_of_add_field(seed in 0u64..1000) {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
            let g = Grid::new(23, 17, 5);
            let c: Vec<[f32; 2]> = (0..g.nodes()).map(|_| [rng.gen_range(-1.0..1.0), 0.0]).collect();
            let cost: Vec<f32> = (0..23 * 17).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let mut f = vec![[0.0; 2]; 23 * 17];
            g.add_field(&c, &mut f);
            let mut p = vec![0.0; g.nodes()];
            g.project(&cost, &mut Vec::new(), &mut p);
            let lhs: f64 = p.iter().zip(&c).map(|(a, b)| f64::from(a * b[0])).sum();
            let rhs: f64 = cost.iter().zip(&f).map(|(a, b)| f64::from(a * b[0])).sum();
            prop_assert!((lhs - rhs).abs() < 1e-3 * (1.0 + rhs.abs()));
        }
    }
}
