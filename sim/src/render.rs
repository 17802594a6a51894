//! The viewer: records an episode as a list of body poses per policy step
//! and renders it to an animated GIF with a side view (from the robot's
//! right, x to the right, z up) above a top view (x to the right, y up).
//!
//! Each collider is drawn as the 2D convex hull of points sampled on its
//! primitive shape (cuboid corners, sphere/cylinder/capsule rings), projected
//! orthographically: exact silhouettes for boxes and spheres, good enough for
//! the rest. Drawing and GIF encoding are done by `plotters` (bitmap backend,
//! GIF feature).

use plotters::prelude::*;
use rapier3d::prelude::*;

use crate::physics::world::World;

/// What a drawn part is, for its colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// Trunk box.
    Trunk,
    /// Leg links and feet.
    Link,
    /// Scoop plates.
    Scoop,
    /// Tray plates.
    Tray,
    /// Objects.
    Object,
}

impl Part {
    fn color(self) -> RGBColor {
        match self {
            Part::Trunk => RGBColor(70, 70, 80),
            Part::Link => RGBColor(140, 140, 150),
            Part::Scoop => RGBColor(235, 130, 30),
            Part::Tray => RGBColor(60, 120, 210),
            Part::Object => RGBColor(210, 40, 40),
        }
    }
}

/// One drawable convex piece: points in its body's frame.
#[derive(Clone, Debug)]
pub struct Piece {
    /// Index into the recording's body list.
    pub body: usize,
    /// Sample points in the body frame, m.
    pub points: Vec<Vec3>,
    /// Colour class.
    pub part: Part,
}

/// A recorded episode: the pieces to draw and the body poses per step.
#[derive(Clone, Debug, Default)]
pub struct Recorder {
    bodies: Vec<RigidBodyHandle>,
    /// Drawable pieces.
    pub pieces: Vec<Piece>,
    /// Body poses per recorded step (same order as the body list).
    pub frames: Vec<Vec<Pose>>,
}

/// Image options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Pixels per metre.
    pub scale: f32,
    /// Width of each view, px.
    pub width: u32,
    /// Height of each view, px.
    pub height: u32,
    /// Draw every n-th recorded step.
    pub every: usize,
    /// Delay between GIF frames, ms.
    pub frame_delay_ms: u32,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self { scale: 500.0, width: 640, height: 360, every: 2, frame_delay_ms: 40 }
    }
}

fn ring(center: Vec3, radius: f32, axis: usize, out: &mut Vec<Vec3>) {
    for k in 0..16 {
        let a = k as f32 * core::f32::consts::TAU / 16.0;
        let (s, c) = a.sin_cos();
        let d = match axis {
            0 => Vec3::new(0.0, c, s),
            1 => Vec3::new(c, 0.0, s),
            _ => Vec3::new(c, s, 0.0),
        };
        out.push(center + d * radius);
    }
}

fn box_corners(h: Vec3, out: &mut Vec<Vec3>) {
    for i in 0..8 {
        let s = Vec3::new(
            if i & 1 == 0 { -1.0 } else { 1.0 },
            if i & 2 == 0 { -1.0 } else { 1.0 },
            if i & 4 == 0 { -1.0 } else { 1.0 },
        );
        out.push(h * s);
    }
}

/// Sample points of a primitive shape in its own frame; compounds give one
/// point set per part.
fn shape_points(shape: &dyn Shape, local: Pose, out: &mut Vec<Vec<Vec3>>) {
    if let Some(c) = shape.as_compound() {
        for (pose, part) in c.shapes() {
            shape_points(part.as_ref(), local * *pose, out);
        }
        return;
    }
    let mut pts = Vec::new();
    if let Some(c) = shape.as_cuboid() {
        box_corners(c.half_extents, &mut pts);
    } else if let Some(c) = shape.as_round_cuboid() {
        box_corners(c.inner_shape.half_extents + Vec3::splat(c.border_radius), &mut pts);
    } else if let Some(b) = shape.as_ball() {
        for axis in 0..3 {
            ring(Vec3::ZERO, b.radius, axis, &mut pts);
        }
    } else if let Some(c) = shape.as_capsule() {
        for e in [c.segment.a, c.segment.b] {
            for axis in 0..3 {
                ring(e, c.radius, axis, &mut pts);
            }
        }
    } else if let Some(c) = shape.as_cylinder() {
        for y in [-c.half_height, c.half_height] {
            ring(Vec3::new(0.0, y, 0.0), c.radius, 1, &mut pts);
        }
    } else {
        let a = shape.compute_local_aabb();
        box_corners((a.maxs - a.mins) * 0.5, &mut pts);
        let c = (a.maxs + a.mins) * 0.5;
        for p in &mut pts {
            *p += c;
        }
    }
    out.push(pts.into_iter().map(|p| local.transform_point(p)).collect());
}

/// 2D convex hull (Andrew's monotone chain), counter-clockwise.
fn hull(mut p: Vec<(f32, f32)>) -> Vec<(f32, f32)> {
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: (f32, f32), a: (f32, f32), b: (f32, f32)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut h: Vec<(f32, f32)> = Vec::with_capacity(p.len() * 2);
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &(f32, f32)>> =
            if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in iter {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

impl Recorder {
    /// Starts a recording of `world`'s robot and objects (the ground is not
    /// drawn; the views show it as a line).
    pub fn new(world: &World) -> Self {
        let phys = world.physics();
        let h = world.handles();
        let mut bodies = vec![h.trunk];
        for b in h.child {
            bodies.push(b);
        }
        for o in &h.objects {
            bodies.push(o.body);
        }
        let mut pieces = Vec::new();
        for (handle, c) in phys.colliders.iter() {
            let Some(parent) = c.parent() else { continue };
            let Some(body) = bodies.iter().position(|&b| b == parent) else { continue };
            let part = if h.scoop.contains(&handle) {
                Part::Scoop
            } else if h.tray.contains(&handle) {
                Part::Tray
            } else if handle == h.trunk_collider {
                Part::Trunk
            } else if h.objects.iter().any(|o| o.collider == handle) {
                Part::Object
            } else {
                Part::Link
            };
            let local = c.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
            let mut sets = Vec::new();
            shape_points(c.shape(), local, &mut sets);
            pieces.extend(sets.into_iter().map(|points| Piece { body, points, part }));
        }
        Self { bodies, pieces, frames: Vec::new() }
    }

    /// Records the current body poses.
    pub fn record(&mut self, world: &World) {
        let phys = world.physics();
        self.frames.push(self.bodies.iter().map(|&b| *phys.bodies[b].position()).collect());
    }

    /// Number of recorded steps.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Renders the recording to an animated GIF at `path`.
    pub fn write_gif(&self, path: &str, o: &RenderOptions) -> std::io::Result<()> {
        let err = |e: String| std::io::Error::other(e);
        let root = BitMapBackend::gif(path, (o.width, o.height * 2), o.frame_delay_ms)
            .map_err(|e| err(e.to_string()))?
            .into_drawing_area();
        for frame in self.frames.iter().step_by(o.every.max(1)) {
            root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
            let (side, top) = root.split_vertically(o.height);
            // Views follow the trunk horizontally.
            let centre = frame[0].translation;
            self.draw_view(&side, frame, o, true, |p| (p.x - centre.x, p.z - 0.3), |p| -p.y)
                .map_err(|e| err(e.to_string()))?;
            self.draw_view(&top, frame, o, false, |p| (p.x - centre.x, p.y - centre.y), |p| p.z)
                .map_err(|e| err(e.to_string()))?;
            root.present().map_err(|e| err(e.to_string()))?;
        }
        Ok(())
    }

    /// Draws one view (with the ground line if `ground`): `project` maps a world point to view metres (origin
    /// at the view centre, y up), `depth` orders pieces (larger = nearer,
    /// drawn last).
    fn draw_view<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, plotters::coord::Shift>,
        frame: &[Pose],
        o: &RenderOptions,
        ground: bool,
        project: impl Fn(Vec3) -> (f32, f32),
        depth: impl Fn(Vec3) -> f32,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let to_px = |(x, y): (f32, f32)| {
            ((o.width as f32 * 0.5 + x * o.scale) as i32, (o.height as f32 * 0.5 - y * o.scale) as i32)
        };
        // (depth, pixel polygon, colour class) per piece.
        type Drawn = (f32, Vec<(i32, i32)>, Part);
        let mut drawn: Vec<Drawn> = Vec::with_capacity(self.pieces.len());
        for piece in &self.pieces {
            let pose = frame[piece.body];
            let world: Vec<Vec3> = piece.points.iter().map(|&p| pose.transform_point(p)).collect();
            let d = world.iter().map(|&p| depth(p)).sum::<f32>() / world.len() as f32;
            let poly = hull(world.iter().map(|&p| project(p)).collect());
            drawn.push((d, poly.into_iter().map(to_px).collect(), piece.part));
        }
        drawn.sort_by(|a, b| a.0.total_cmp(&b.0));
        if ground {
            // The ground (z = 0) as a line.
            let y = to_px(project(Vec3::ZERO)).1;
            area.draw(&PathElement::new(vec![(0, y), (o.width as i32, y)], BLACK))?;
        }
        for (_, poly, part) in drawn {
            if poly.len() >= 3 {
                area.draw(&Polygon::new(poly.clone(), part.color().filled()))?;
                let mut outline = poly;
                outline.push(outline[0]);
                area.draw(&PathElement::new(outline, BLACK.mix(0.6)))?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_a_square_with_an_inner_point() {
        let h = hull(vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.5, 0.5)]);
        assert_eq!(h.len(), 4);
    }
}
