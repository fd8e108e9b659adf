//! The scene a simulation runs: bodies (circle, box, convex polygon), static polyline
//! obstacles, gravity, timing (thesis ch. 5 §4: the source and target animations are
//! 2D rigid-body simulations). Written in RON; coordinates are pixels of a `size` canvas,
//! x right, y down, angles in radians (positive turns x towards y).

use serde::{Deserialize, Serialize};

use crate::error::RigidError;
use crate::geom::{self, P};

/// A body's proxy geometry (the paper's bounding circle, square or closed polygon).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// A disk of `radius` px.
    Circle { radius: f64 },
    /// A `w × h` px rectangle centred on the body's position.
    Box { w: f64, h: f64 },
    /// A convex polygon, vertices in the body frame (px), either winding.
    Polygon { points: Vec<P> },
}

fn one() -> f64 {
    1.0
}
fn half() -> f64 {
    0.5
}

/// One dynamic body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Body {
    pub shape: Shape,
    /// Initial centroid position (px). Default value: none (required).
    pub pos: P,
    /// Initial velocity (px/s). Default value: (0, 0).
    #[serde(default)]
    pub vel: P,
    /// Initial angle (rad). Default value: 0.
    #[serde(default)]
    pub angle: f64,
    /// Initial angular velocity (rad/s). Default value: 0.
    #[serde(default)]
    pub angvel: f64,
    /// Density (mass per px²). Default value: 1.
    #[serde(default = "one")]
    pub density: f64,
    /// Restitution (bounciness, 0–1). Default value: 0.5.
    #[serde(default = "half")]
    pub restitution: f64,
    /// Friction coefficient. Default value: 0.5.
    #[serde(default = "half")]
    pub friction: f64,
}

/// A static obstacle: ground, a wall or a ramp as an open polyline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Obstacle {
    /// Vertices (px), at least two.
    pub points: Vec<P>,
    /// Restitution. Default value: 0.5.
    #[serde(default = "half")]
    pub restitution: f64,
    /// Friction. Default value: 0.5.
    #[serde(default = "half")]
    pub friction: f64,
}

fn gravity() -> P {
    [0.0, 600.0]
}
fn fps() -> f64 {
    24.0
}
fn substeps() -> usize {
    8
}
fn size() -> [usize; 2] {
    [256, 256]
}

/// A whole scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    pub bodies: Vec<Body>,
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    /// Gravity (px/s², y down). Default value: (0, 600).
    #[serde(default = "gravity")]
    pub gravity: P,
    /// Frames per second. Default value: 24 (the thesis' animations).
    #[serde(default = "fps")]
    pub fps: f64,
    /// Physics steps per frame. Default value: 8.
    #[serde(default = "substeps")]
    pub substeps: usize,
    /// Frames simulated (frame 0 is the initial state).
    pub frames: usize,
    /// Canvas width and height (px). Default value: (256, 256).
    #[serde(default = "size")]
    pub size: [usize; 2],
}

impl Scene {
    /// Parses a RON scene and validates it.
    pub fn from_ron(text: &str) -> Result<Scene, RigidError> {
        let s: Scene = ron::from_str(text).map_err(|e| RigidError::Parse(e.to_string()))?;
        s.validate()?;
        Ok(s)
    }

    /// The scene as RON (pretty, deterministic).
    pub fn to_ron(&self) -> String {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default())
            .expect("a scene serializes")
    }

    /// Checks ranges, convexity and that nothing overlaps at frame 0.
    pub fn validate(&self) -> Result<(), RigidError> {
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return Err(RigidError::invalid(
                "fps",
                format!("{} is not > 0", self.fps),
            ));
        }
        if self.substeps == 0 || self.substeps > 1000 {
            return Err(RigidError::invalid("substeps", "must be 1–1000"));
        }
        if self.frames == 0 || self.frames > 100_000 {
            return Err(RigidError::invalid("frames", "must be 1–100000"));
        }
        if self.size[0] < 8 || self.size[1] < 8 || self.size[0] * self.size[1] > 1 << 24 {
            return Err(RigidError::invalid("size", "must be ≥ 8 and ≤ 16 Mpx"));
        }
        if !self.gravity.iter().all(|g| g.is_finite()) {
            return Err(RigidError::invalid("gravity", "not finite"));
        }
        for (i, b) in self.bodies.iter().enumerate() {
            validate_body(i, b)?;
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            validate_obstacle(i, o)?;
        }
        self.check_overlaps()
    }

    fn check_overlaps(&self) -> Result<(), RigidError> {
        let polys: Vec<Vec<P>> = self
            .bodies
            .iter()
            .map(|b| b.outline_at(b.pos, b.angle, 64))
            .collect();
        for i in 0..polys.len() {
            for j in i + 1..polys.len() {
                if let Some(depth) = geom::convex_overlap(&polys[i], &polys[j]) {
                    return Err(RigidError::Overlap {
                        a: i,
                        b: format!("bodies[{j}]"),
                        depth,
                    });
                }
            }
            for (k, o) in self.obstacles.iter().enumerate() {
                let depth = geom::polyline_penetration(&polys[i], &o.points);
                if depth > 0.01 {
                    return Err(RigidError::Overlap {
                        a: i,
                        b: format!("obstacles[{k}]"),
                        depth,
                    });
                }
            }
        }
        Ok(())
    }
}

fn validate_body(i: usize, b: &Body) -> Result<(), RigidError> {
    let f = |name: &str| format!("bodies[{i}].{name}");
    let finite = [b.pos[0], b.pos[1], b.vel[0], b.vel[1], b.angle, b.angvel];
    if !finite.iter().all(|x| x.is_finite()) {
        return Err(RigidError::invalid(f("pos/vel/angle/angvel"), "not finite"));
    }
    if !(b.density.is_finite() && b.density > 0.0) {
        return Err(RigidError::invalid(
            f("density"),
            format!("{} is not > 0", b.density),
        ));
    }
    if !(0.0..=1.0).contains(&b.restitution) {
        return Err(RigidError::invalid(f("restitution"), "must be in 0–1"));
    }
    if !(b.friction.is_finite() && b.friction >= 0.0) {
        return Err(RigidError::invalid(f("friction"), "must be ≥ 0"));
    }
    match &b.shape {
        Shape::Circle { radius } if !(radius.is_finite() && *radius >= 1.0) => Err(
            RigidError::invalid(f("radius"), format!("{radius} is not ≥ 1 px")),
        ),
        Shape::Box { w, h } if !(w.is_finite() && h.is_finite() && *w >= 1.0 && *h >= 1.0) => {
            Err(RigidError::invalid(f("w/h"), "must be ≥ 1 px"))
        }
        Shape::Polygon { points } => {
            if points.len() < 3 || !points.iter().flatten().all(|x| x.is_finite()) {
                return Err(RigidError::invalid(
                    f("points"),
                    "needs ≥ 3 finite vertices",
                ));
            }
            if geom::area(points).abs() < 1.0 {
                return Err(RigidError::invalid(f("points"), "the polygon has no area"));
            }
            match geom::non_convex_vertex(points) {
                Some(vertex) => Err(RigidError::NonConvex { body: i, vertex }),
                None => Ok(()),
            }
        }
        _ => Ok(()),
    }
}

fn validate_obstacle(i: usize, o: &Obstacle) -> Result<(), RigidError> {
    if o.points.len() < 2 || !o.points.iter().flatten().all(|x| x.is_finite()) {
        return Err(RigidError::invalid(
            format!("obstacles[{i}].points"),
            "needs ≥ 2 finite vertices",
        ));
    }
    if !((0.0..=1.0).contains(&o.restitution) && o.friction.is_finite() && o.friction >= 0.0) {
        return Err(RigidError::invalid(
            format!("obstacles[{i}]"),
            "restitution in 0–1, friction ≥ 0",
        ));
    }
    Ok(())
}

impl Body {
    /// The body's outline in its own frame (centroid at the origin), counter-clockwise in
    /// y-down pixels; a circle as `n` vertices.
    pub fn local_outline(&self, n: usize) -> Vec<P> {
        match &self.shape {
            Shape::Circle { radius } => (0..n)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / n as f64;
                    [radius * a.cos(), radius * a.sin()]
                })
                .collect(),
            Shape::Box { w, h } => {
                let (x, y) = (w / 2.0, h / 2.0);
                vec![[-x, -y], [x, -y], [x, y], [-x, y]]
            }
            Shape::Polygon { points } => {
                let c = geom::centroid(points);
                let mut v: Vec<P> = points.iter().map(|p| [p[0] - c[0], p[1] - c[1]]).collect();
                if geom::area(&v) < 0.0 {
                    v.reverse();
                }
                v
            }
        }
    }

    /// The outline placed at centroid `c`, turned by `angle`.
    pub fn outline_at(&self, c: P, angle: f64, n: usize) -> Vec<P> {
        geom::place(&self.local_outline(n), c, angle)
    }

    /// The body's size scale (px): the circumradius of its outline.
    pub fn scale(&self) -> f64 {
        self.local_outline(16)
            .iter()
            .map(|p| p[0].hypot(p[1]))
            .fold(0.0, f64::max)
    }

    /// Order of rotational symmetry: 0 for a circle (infinite), 4 for a square, 2 for a
    /// rectangle, 1 for a polygon.
    pub fn symmetry(&self) -> u32 {
        match &self.shape {
            Shape::Circle { .. } => 0,
            Shape::Box { w, h } if (w - h).abs() < 1e-9 => 4,
            Shape::Box { .. } => 2,
            Shape::Polygon { .. } => 1,
        }
    }
}
