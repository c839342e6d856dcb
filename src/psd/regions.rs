//! The image pipeline of seed 004 §2.3: Gaussian filter, threshold (Otsu or given), connected
//! regions, and per region the major and minor axis lengths of the ellipse with the same
//! second moments, as MATLAB `regionprops` computes them: with normalised central moments
//! `uxx = Σx²/N + 1/12`, `uyy = Σy²/N + 1/12`, `uxy = Σxy/N` (pixel units, the 1/12 being a
//! unit pixel's own moment), `major, minor = 2√2 √(uxx + uyy ± √((uxx − uyy)² + 4uxy²))`.

use image::{GrayImage, Luma};
use imageproc::region_labelling::{Connectivity, connected_components};

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Threshold {
    Otsu,
    /// Grey level (0–255): pixels above it are foreground.
    Level(u8),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    pub area_px: u64,
    /// Centroid, pixels.
    pub centroid: (f64, f64),
    pub major_px: f64,
    pub minor_px: f64,
    /// Angle of the major axis from the image x axis, rad.
    pub orientation: f64,
    pub touches_border: bool,
}

/// Blurs (σ in pixels; 0 for none) and thresholds; returns the binary image and the level.
pub fn binarise(img: &GrayImage, sigma_px: f32, threshold: Threshold) -> (GrayImage, u8) {
    let blurred = if sigma_px > 0.0 { imageproc::filter::gaussian_blur_f32(img, sigma_px) } else { img.clone() };
    let level = match threshold {
        Threshold::Otsu => imageproc::contrast::otsu_level(&blurred),
        Threshold::Level(l) => l,
    };
    let bin = GrayImage::from_fn(img.width(), img.height(), |x, y| Luma([if blurred.get_pixel(x, y)[0] > level { 255 } else { 0 }]));
    (bin, level)
}

/// Moments of one set of pixels.
#[derive(Clone, Copy, Debug, Default)]
struct Moments {
    n: u64,
    sx: f64,
    sy: f64,
    sxx: f64,
    syy: f64,
    sxy: f64,
    border: bool,
}

impl Moments {
    fn add(&mut self, x: f64, y: f64, border: bool) {
        self.n += 1;
        self.sx += x;
        self.sy += y;
        self.sxx += x * x;
        self.syy += y * y;
        self.sxy += x * y;
        self.border |= border;
    }

    fn merge(&mut self, o: &Moments) {
        self.n += o.n;
        self.sx += o.sx;
        self.sy += o.sy;
        self.sxx += o.sxx;
        self.syy += o.syy;
        self.sxy += o.sxy;
        self.border |= o.border;
    }

    fn region(&self) -> Region {
        let n = self.n as f64;
        let (cx, cy) = (self.sx / n, self.sy / n);
        let uxx = self.sxx / n - cx * cx + 1.0 / 12.0;
        let uyy = self.syy / n - cy * cy + 1.0 / 12.0;
        let uxy = self.sxy / n - cx * cy;
        let common = ((uxx - uyy).powi(2) + 4.0 * uxy * uxy).sqrt();
        let k = 2.0 * 2f64.sqrt();
        Region {
            area_px: self.n,
            centroid: (cx, cy),
            major_px: k * (uxx + uyy + common).sqrt(),
            minor_px: k * (uxx + uyy - common).max(0.0).sqrt(),
            orientation: 0.5 * (2.0 * uxy).atan2(uxx - uyy),
            touches_border: self.border,
        }
    }
}

/// Per-label moments of the 8-connected foreground regions of a binary image.
fn label_moments(bin: &GrayImage) -> Vec<Moments> {
    let labels = connected_components(bin, Connectivity::Eight, Luma([0u8]));
    let (w, h) = bin.dimensions();
    let count = labels.pixels().map(|p| p[0]).max().unwrap_or(0) as usize;
    let mut m = vec![Moments::default(); count];
    for (x, y, l) in labels.enumerate_pixels() {
        if l[0] == 0 {
            continue;
        }
        let border = x == 0 || y == 0 || x == w - 1 || y == h - 1;
        // Pixel centres at integer + 0.5.
        m[l[0] as usize - 1].add(x as f64 + 0.5, y as f64 + 0.5, border);
    }
    m
}

/// The regions of an image, after blur and threshold (border-touching ones included; callers
/// drop them as the lab method does).
pub fn regions(img: &GrayImage, sigma_px: f32, threshold: Threshold) -> Vec<Region> {
    let (bin, _) = binarise(img, sigma_px, threshold);
    label_moments(&bin).iter().map(|m| m.region()).collect()
}

/// All foreground of an image as one particle (a singulated cluster whose projection falls
/// apart into pieces is still one particle to a dynamic image analyser).
pub fn single_region(img: &GrayImage, sigma_px: f32, threshold: Threshold) -> Option<Region> {
    let (bin, _) = binarise(img, sigma_px, threshold);
    let mut all = Moments::default();
    for m in label_moments(&bin) {
        all.merge(&m);
    }
    (all.n > 0).then(|| all.region())
}
