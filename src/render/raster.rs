//! A small CPU ray caster for pictures of a trial: solids (parry shapes at world poses, one
//! colour each) shaded by a headlight, and arrows and markers drawn over them so that contact
//! forces and virtual fingers inside a grasp stay visible. Pinhole camera, z up. Deterministic:
//! the same picture and camera give the same bytes.

use crate::math::{Pose, Vec3};
use rapier3d::parry::query::Ray;
use rapier3d::prelude::SharedShape;

/// An RGB colour, components in [0, 1].
pub type Colour = [f32; 3];

/// A shape at a world pose with a colour.
#[derive(Clone)]
pub struct Solid {
    /// Shape (parry).
    pub shape: SharedShape,
    /// World pose of the shape.
    pub pose: Pose,
    /// Base colour.
    pub colour: Colour,
    /// Part of what the camera frames (the hand and the object; not the table).
    pub focus: bool,
}

/// An arrow from `from` along unit `dir`, `length` m long, drawn over the solids.
#[derive(Clone, Copy, Debug)]
pub struct Arrow {
    /// Tail, world, m.
    pub from: Vec3,
    /// Unit direction.
    pub dir: Vec3,
    /// Length, m.
    pub length: f32,
    /// Shaft radius, m.
    pub radius: f32,
    /// Colour.
    pub colour: Colour,
}

/// What to draw, all in the world frame.
#[derive(Clone, Default)]
pub struct Picture {
    /// Shaded, depth-tested solids.
    pub solids: Vec<Solid>,
    /// Arrows and markers, drawn on top of the solids (depth-tested among themselves).
    pub overlay: Vec<Solid>,
}

impl Picture {
    /// Adds an arrow (a cylinder shaft and a cone head) to the overlay.
    pub fn arrow(&mut self, a: Arrow) {
        let dir = a.dir.normalize_or_zero();
        if dir == Vec3::ZERO || !a.length.is_finite() || a.length <= 0.0 {
            return;
        }
        // parry's cylinders and cones run along their local y.
        let rot = crate::math::rotation_arc(Vec3::Y, dir);
        let head = (a.radius * 4.0).min(a.length * 0.5);
        let shaft = a.length - head;
        if shaft > 0.0 {
            self.overlay.push(Solid {
                shape: SharedShape::cylinder(shaft / 2.0, a.radius),
                pose: Pose::from_parts(a.from + dir * (shaft / 2.0), rot),
                colour: a.colour,
                focus: false,
            });
        }
        self.overlay.push(Solid {
            shape: SharedShape::cone(head / 2.0, a.radius * 2.2),
            pose: Pose::from_parts(a.from + dir * (shaft + head / 2.0), rot),
            colour: a.colour,
            focus: false,
        });
    }
    /// Adds a ball marker to the overlay.
    pub fn marker(&mut self, at: Vec3, radius: f32, colour: Colour) {
        self.overlay.push(Solid {
            shape: SharedShape::ball(radius),
            pose: Pose::from_translation(at),
            colour,
            focus: false,
        });
    }
    /// Bounding sphere (centre, radius) of the focus solids (all solids if none is marked).
    pub fn focus_sphere(&self) -> (Vec3, f32) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        let any = self.solids.iter().any(|s| s.focus);
        for s in self.solids.iter().filter(|s| s.focus || !any) {
            let b = s.shape.compute_aabb(&s.pose);
            lo = lo.min(b.mins);
            hi = hi.max(b.maxs);
        }
        if !lo.is_finite() || !hi.is_finite() {
            return (Vec3::ZERO, 0.1);
        }
        ((lo + hi) / 2.0, ((hi - lo).length() / 2.0).max(0.01))
    }
}

/// A pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye, world, m.
    pub eye: Vec3,
    /// Point looked at, world, m.
    pub target: Vec3,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
    /// Image width, px.
    pub width: usize,
    /// Image height, px.
    pub height: usize,
}

impl Camera {
    /// A camera looking along `view_dir` (from the eye towards the scene) that frames the
    /// sphere (`centre`, `radius`), z up (or y if the view is vertical).
    pub fn framing(centre: Vec3, radius: f32, view_dir: Vec3, width: usize, height: usize) -> Self {
        let fov_y_deg = 30.0f32;
        let d = view_dir.normalize_or(Vec3::new(-1.0, -1.0, -0.6).normalize());
        let half =
            (fov_y_deg.to_radians() / 2.0).tan() * (width.min(height) as f32 / height as f32);
        let dist = radius * 1.08 / half.min((fov_y_deg.to_radians() / 2.0).sin());
        Camera {
            eye: centre - d * dist,
            target: centre,
            fov_y_deg,
            width,
            height,
        }
    }
    /// Camera → world rotation (camera looks along +z, x right, y down in the image).
    fn basis(&self) -> (Vec3, Vec3, Vec3) {
        let f = (self.target - self.eye).normalize_or(Vec3::X);
        let up0 = if f.z.abs() > 0.99 { Vec3::Y } else { Vec3::Z };
        let right = f.cross(up0).normalize();
        let down = f.cross(right);
        (right, down, f)
    }
    /// The pixel (x, y) a world point projects to, if it is in front of the camera.
    pub fn project(&self, p: Vec3) -> Option<(f32, f32)> {
        let (r, d, f) = self.basis();
        let v = p - self.eye;
        let z = v.dot(f);
        if z <= 1e-6 {
            return None;
        }
        let t = (self.fov_y_deg.to_radians() / 2.0).tan();
        let (w, h) = (self.width as f32, self.height as f32);
        let x = (v.dot(r) / z / t) * (h / 2.0) + w / 2.0;
        let y = (v.dot(d) / z / t) * (h / 2.0) + h / 2.0;
        Some((x, y))
    }
    fn ray(&self, px: f32, py: f32, basis: (Vec3, Vec3, Vec3)) -> Ray {
        let (r, d, f) = basis;
        let t = (self.fov_y_deg.to_radians() / 2.0).tan();
        let (w, h) = (self.width as f32, self.height as f32);
        let u = (px - w / 2.0) / (h / 2.0) * t;
        let v = (py - h / 2.0) / (h / 2.0) * t;
        Ray::new(self.eye, (f + r * u + d * v).normalize())
    }
}

/// An RGB image, 8 bits per channel, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    /// `3 * width * height` bytes.
    pub data: Vec<u8>,
}

impl RgbImage {
    /// An image filled with `c`.
    pub fn filled(width: usize, height: usize, c: [u8; 3]) -> Self {
        RgbImage {
            width,
            height,
            data: c.repeat(width * height),
        }
    }
    /// Pixel (x, y).
    pub fn at(&self, x: usize, y: usize) -> [u8; 3] {
        let i = 3 * (y * self.width + x);
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }
    /// Sets pixel (x, y) (ignored outside the image).
    pub fn set(&mut self, x: usize, y: usize, c: [u8; 3]) {
        if x < self.width && y < self.height {
            let i = 3 * (y * self.width + x);
            self.data[i..i + 3].copy_from_slice(&c);
        }
    }
    /// Copies `other` into this image with its top-left corner at (x0, y0).
    pub fn blit(&mut self, other: &RgbImage, x0: usize, y0: usize) {
        for y in 0..other.height {
            for x in 0..other.width {
                self.set(x0 + x, y0 + y, other.at(x, y));
            }
        }
    }
    /// PNG bytes (deterministic: fixed compression, no metadata).
    pub fn png(&self) -> Vec<u8> {
        use image::ImageEncoder;
        let mut out = Vec::new();
        image::codecs::png::PngEncoder::new_with_quality(
            &mut out,
            image::codecs::png::CompressionType::Best,
            image::codecs::png::FilterType::Adaptive,
        )
        .write_image(
            &self.data,
            self.width as u32,
            self.height as u32,
            image::ExtendedColorType::Rgb8,
        )
        .expect("an in-memory RGB8 PNG of consistent size always encodes");
        out
    }
}

/// Background colour.
pub const BACKGROUND: [u8; 3] = [250, 250, 252];

struct Prepared<'a> {
    solid: &'a Solid,
    // Pixel bounding box (inclusive), from the projected AABB corners.
    x0: usize,
    x1: usize,
    y0: usize,
    y1: usize,
}

fn prepare<'a>(solids: &'a [Solid], cam: &Camera) -> Vec<Prepared<'a>> {
    let (w, h) = (cam.width, cam.height);
    solids
        .iter()
        .filter_map(|s| {
            let b = s.shape.compute_aabb(&s.pose);
            let (mut x0, mut x1, mut y0, mut y1) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
            for i in 0..8 {
                let c = Vec3::new(
                    if i & 1 == 0 { b.mins.x } else { b.maxs.x },
                    if i & 2 == 0 { b.mins.y } else { b.maxs.y },
                    if i & 4 == 0 { b.mins.z } else { b.maxs.z },
                );
                match cam.project(c) {
                    Some((x, y)) => {
                        x0 = x0.min(x);
                        x1 = x1.max(x);
                        y0 = y0.min(y);
                        y1 = y1.max(y);
                    }
                    // A corner behind the eye: the box may cover any pixel.
                    None => {
                        (x0, x1, y0, y1) = (0.0, w as f32, 0.0, h as f32);
                        break;
                    }
                }
            }
            if x1 < 0.0 || y1 < 0.0 || x0 > w as f32 || y0 > h as f32 {
                return None;
            }
            let cl = |v: f32, n: usize| (v.max(0.0) as usize).min(n - 1);
            Some(Prepared {
                solid: s,
                x0: cl(x0.floor(), w),
                x1: cl(x1.ceil(), w),
                y0: cl(y0.floor(), h),
                y1: cl(y1.ceil(), h),
            })
        })
        .collect()
}

fn nearest(list: &[&Prepared], ray: &Ray) -> Option<(f32, Vec3, Colour)> {
    let mut best: Option<(f32, Vec3, Colour)> = None;
    for p in list {
        let max = best.map_or(100.0, |b| b.0);
        let hit = match p.solid.shape.as_cylinder() {
            Some(c) => ray_cylinder(&p.solid.pose, c.half_height, c.radius, ray, max),
            None => p
                .solid
                .shape
                .cast_ray_and_get_normal(&p.solid.pose, ray, max, true)
                .map(|h| (h.time_of_impact, h.normal)),
        };
        if let Some((toi, normal)) = hit {
            if best.is_none_or(|b| toi < b.0) {
                best = Some((toi, normal, p.solid.colour));
            }
        }
    }
    best
}

/// Ray against a solid cylinder along its local y (half height `hh`, radius `r`), exactly:
/// parry's generic cast is iterative and frays the rims of the caps in a picture.
fn ray_cylinder(pose: &Pose, hh: f32, r: f32, ray: &Ray, max: f32) -> Option<(f32, Vec3)> {
    let inv = pose.inverse();
    let o = inv.transform_point(ray.origin);
    let d = inv.rotation * ray.dir;
    let mut best: Option<(f32, Vec3)> = None;
    let mut consider = |t: f32, n: Vec3| {
        if t >= 0.0 && t <= max && best.is_none_or(|b| t < b.0) {
            best = Some((t, n));
        }
    };
    // Side: (ox + t dx)^2 + (oz + t dz)^2 = r^2, |y| <= hh.
    let a = d.x * d.x + d.z * d.z;
    if a > 1e-12 {
        let b = o.x * d.x + o.z * d.z;
        let c = o.x * o.x + o.z * o.z - r * r;
        let disc = b * b - a * c;
        if disc >= 0.0 {
            let t = (-b - disc.sqrt()) / a;
            let y = o.y + t * d.y;
            if y.abs() <= hh {
                let p = o + d * t;
                consider(t, Vec3::new(p.x, 0.0, p.z).normalize_or_zero());
            }
        }
    }
    // Caps.
    if d.y.abs() > 1e-12 {
        for (y, ny) in [(hh, 1.0f32), (-hh, -1.0)] {
            let t = (y - o.y) / d.y;
            let p = o + d * t;
            if p.x * p.x + p.z * p.z <= r * r {
                consider(t, Vec3::new(0.0, ny, 0.0));
            }
        }
    }
    best.map(|(t, n)| (t, pose.rotation * n))
}

fn shade(c: Colour, normal: Vec3, dir: Vec3) -> [u8; 3] {
    // Headlight plus a little light from above, so faces facing the camera are bright and
    // the table reads as a floor.
    let n = normal.normalize_or_zero();
    let head = (-n.dot(dir)).abs();
    let sky = n.dot(Vec3::new(0.3, 0.2, 0.93).normalize()).max(0.0);
    let k = (0.28 + 0.55 * head + 0.2 * sky).min(1.0);
    let px = |v: f32| ((v * k).clamp(0.0, 1.0) * 255.0).round() as u8;
    [px(c[0]), px(c[1]), px(c[2])]
}

/// Draws `pic` with `cam`: one ray per pixel through its centre.
pub fn draw(pic: &Picture, cam: &Camera) -> RgbImage {
    let (w, h) = (cam.width.max(1), cam.height.max(1));
    let cam = Camera {
        width: w,
        height: h,
        ..*cam
    };
    let mut img = RgbImage::filled(w, h, BACKGROUND);
    let solids = prepare(&pic.solids, &cam);
    let overlay = prepare(&pic.overlay, &cam);
    let basis = cam.basis();
    // Per 16-px tile, the solids whose box reaches it.
    const TILE: usize = 16;
    let tiles_x = w.div_ceil(TILE);
    let in_tile = |list: &'_ [Prepared<'_>], tx: usize, ty: usize| -> Vec<usize> {
        let (x0, y0) = (tx * TILE, ty * TILE);
        let (x1, y1) = ((x0 + TILE - 1).min(w - 1), (y0 + TILE - 1).min(h - 1));
        (0..list.len())
            .filter(|&i| {
                let p = &list[i];
                p.x0 <= x1 && p.x1 >= x0 && p.y0 <= y1 && p.y1 >= y0
            })
            .collect()
    };
    for ty in 0..h.div_ceil(TILE) {
        for tx in 0..tiles_x {
            let s: Vec<&Prepared> = in_tile(&solids, tx, ty)
                .into_iter()
                .map(|i| &solids[i])
                .collect();
            let o: Vec<&Prepared> = in_tile(&overlay, tx, ty)
                .into_iter()
                .map(|i| &overlay[i])
                .collect();
            if s.is_empty() && o.is_empty() {
                continue;
            }
            for y in ty * TILE..((ty + 1) * TILE).min(h) {
                for x in tx * TILE..((tx + 1) * TILE).min(w) {
                    let ray = cam.ray(x as f32 + 0.5, y as f32 + 0.5, basis);
                    let pick = |l: &[&Prepared]| {
                        let here: Vec<&Prepared> = l
                            .iter()
                            .copied()
                            .filter(|p| p.x0 <= x && p.x1 >= x && p.y0 <= y && p.y1 >= y)
                            .collect();
                        nearest(&here, &ray)
                    };
                    if let Some((_, n, c)) = pick(&o).or_else(|| pick(&s)) {
                        img.set(x, y, shade(c, n, ray.dir));
                    }
                }
            }
        }
    }
    img
}
