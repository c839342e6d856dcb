//! Orthographic greyscale rendering of sphere sets: each sphere projects to a disc; a pixel's
//! grey level is the fraction of its 4 × 4 subsamples covered by the union of the discs
//! (particles bright on black).

use crate::math::Vec3;
use image::GrayImage;

/// Image plane: pixel (i, j) covers `[u0 + i/s, u0 + (i+1)/s] × [v1 − (j+1)/s, v1 − j/s]` in
/// the (u, v) coordinates of the plane normal to the view direction (s = pixels per metre).
#[derive(Clone, Copy, Debug)]
pub struct View {
    pub u: Vec3,
    pub v: Vec3,
    pub u0: f64,
    pub v1: f64,
    pub px_per_m: f64,
    pub width: u32,
    pub height: u32,
}

impl View {
    /// Image axes for a view direction: u ⟂ d, v = d × u (right-handed, looking along d).
    pub fn axes(direction: &Vec3) -> (Vec3, Vec3) {
        let d = direction.normalize();
        let a = if d.x.abs() < 0.9 { Vec3::x() } else { Vec3::y() };
        let u = (a - d * a.dot(&d)).normalize();
        (u, d.cross(&u))
    }

    /// The spheres' projected bounding box on the image axes (u, v): (lo_u, hi_u, lo_v, hi_v),
    /// m; infinite bounds for no spheres.
    pub fn extent(spheres: &[(Vec3, f64)], u: &Vec3, v: &Vec3) -> (f64, f64, f64, f64) {
        let (mut lo_u, mut hi_u, mut lo_v, mut hi_v) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for (c, r) in spheres {
            let (cu, cv) = (c.dot(u), c.dot(v));
            lo_u = lo_u.min(cu - r);
            hi_u = hi_u.max(cu + r);
            lo_v = lo_v.min(cv - r);
            hi_v = hi_v.max(cv + r);
        }
        (lo_u, hi_u, lo_v, hi_v)
    }

    /// A view that frames the spheres with `margin_px` of background on every side.
    pub fn framing(spheres: &[(Vec3, f64)], direction: &Vec3, px_per_m: f64, margin_px: u32) -> View {
        let (u, v) = Self::axes(direction);
        let (mut lo_u, mut hi_u, mut lo_v, mut hi_v) = Self::extent(spheres, &u, &v);
        if !lo_u.is_finite() {
            (lo_u, hi_u, lo_v, hi_v) = (0.0, 0.0, 0.0, 0.0);
        }
        let m = margin_px as f64 / px_per_m;
        let width = (((hi_u - lo_u) * px_per_m).ceil() as u32 + 2 * margin_px).max(1);
        let height = (((hi_v - lo_v) * px_per_m).ceil() as u32 + 2 * margin_px).max(1);
        View { u, v, u0: lo_u - m, v1: hi_v + m, px_per_m, width, height }
    }

    /// Pixel coordinates (continuous) of a world point.
    pub fn to_pixel(&self, p: &Vec3) -> (f64, f64) {
        ((p.dot(&self.u) - self.u0) * self.px_per_m, (self.v1 - p.dot(&self.v)) * self.px_per_m)
    }
}

/// Renders the spheres (centre, radius) into a greyscale image.
pub fn render(spheres: &[(Vec3, f64)], view: &View) -> GrayImage {
    const SUB: usize = 4;
    let (w, h) = (view.width as usize, view.height as usize);
    let mut masks = vec![0u16; w * h];
    for (c, r) in spheres {
        let (px, py) = view.to_pixel(c);
        let rp = r * view.px_per_m;
        let (i0, i1) = (((px - rp).floor().max(0.0)) as usize, ((px + rp).ceil().max(0.0) as usize).min(w));
        let (j0, j1) = (((py - rp).floor().max(0.0)) as usize, ((py + rp).ceil().max(0.0) as usize).min(h));
        for j in j0..j1 {
            for i in i0..i1 {
                let mut covered = 0u16;
                for sj in 0..SUB {
                    for si in 0..SUB {
                        let x = i as f64 + (si as f64 + 0.5) / SUB as f64 - px;
                        let y = j as f64 + (sj as f64 + 0.5) / SUB as f64 - py;
                        if x * x + y * y <= rp * rp {
                            covered |= 1 << (sj * SUB + si);
                        }
                    }
                }
                masks[j * w + i] |= covered;
            }
        }
    }
    let scale = 255.0 / (SUB * SUB) as f64;
    GrayImage::from_fn(view.width, view.height, |i, j| image::Luma([(masks[j as usize * w + i as usize].count_ones() as f64 * scale).round() as u8]))
}
