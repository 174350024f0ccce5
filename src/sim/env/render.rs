//! Top-down rendering: the scene is drawn at `image_size · render_scale` pixels and each
//! observation pixel is the mean of its `render_scale²` high-resolution pixels (the paper's
//! "downscaled" view).
//!
//! Images are f32 RGB in [0, 1], row-major with the channel last: the value of channel `c` of
//! the pixel in row `y` (from the top) and column `x` (from the left) of an `s × s` image is
//! at index `(y · s + x) · 3 + c`. Observations are flattened this way to 768 values.

use super::track::Track;
use crate::config::rgb;
use crate::config::EnvConfig;

/// A car to draw: where it is and its colour.
pub struct CarSprite {
    pub centre: [f64; 2],
    pub colour: [f32; 3],
}

#[derive(Debug, Clone)]
pub struct Renderer {
    size: usize,
    scale: usize,
    car_radius: f64,
    patch: usize,
    /// Ground and tarmac at high resolution, `hi × hi × 3`.
    background_hi: Vec<f32>,
    /// `background_hi` area-averaged down, `size × size × 3`.
    background: Vec<f32>,
}

impl Renderer {
    pub fn new(cfg: &EnvConfig, track: &Track) -> Self {
        let (size, scale) = (cfg.image_size, cfg.render_scale);
        let hi = size * scale;
        let half_width = cfg.max_lane_offset() + cfg.car_radius + cfg.track_margin;
        let on_track = tarmac_mask(track, hi, half_width);
        let mut background_hi = vec![0.0; hi * hi * 3];
        for (pixel, &tarmac) in background_hi.chunks_exact_mut(3).zip(&on_track) {
            let colour = rgb(if tarmac { cfg.track_colour } else { cfg.background_colour });
            pixel.copy_from_slice(&colour);
        }
        let background = downscale(&background_hi, size, scale);
        Renderer { size, scale, car_radius: cfg.car_radius, patch: cfg.cue_patch, background_hi, background }
    }

    /// Side of the high-resolution image.
    pub fn high_size(&self) -> usize {
        self.size * self.scale
    }

    /// Renders the observation (`size × size × 3`) into `out`.
    pub fn observe(&self, cars: &[CarSprite], patch: Option<[f32; 3]>, out: &mut [f32]) {
        assert_eq!(out.len(), self.background.len(), "observation buffer has the wrong length");
        out.copy_from_slice(&self.background);
        let hi = self.high_size();
        let weight = 1.0 / (self.scale * self.scale) as f32;
        // Each covered high-resolution pixel swaps its background share for the car's colour.
        for car in cars {
            self.for_each_covered_pixel(car.centre, |y, x| {
                let src = (y * hi + x) * 3;
                let dst = ((y / self.scale) * self.size + x / self.scale) * 3;
                for c in 0..3 {
                    out[dst + c] += weight * (car.colour[c] - self.background_hi[src + c]);
                }
            });
        }
        if let Some(colour) = patch {
            fill_square(out, self.size, self.patch, colour);
        }
        // Round-off of the incremental update must not leave [0, 1].
        out.iter_mut().for_each(|v| *v = v.clamp(0.0, 1.0));
    }

    /// Renders the high-resolution scene (`hi × hi × 3`), as a person would see it.
    pub fn render_high(&self, cars: &[CarSprite], patch: Option<[f32; 3]>) -> Vec<f32> {
        let hi = self.high_size();
        let mut img = self.background_hi.clone();
        for car in cars {
            self.for_each_covered_pixel(car.centre, |y, x| {
                img[(y * hi + x) * 3..][..3].copy_from_slice(&car.colour);
            });
        }
        if let Some(colour) = patch {
            fill_square(&mut img, hi, self.patch * self.scale, colour);
        }
        img
    }

    /// Calls `f(row, column)` for every high-resolution pixel whose centre lies in the car's disc.
    fn for_each_covered_pixel(&self, centre: [f64; 2], mut f: impl FnMut(usize, usize)) {
        let hi = self.high_size();
        let px = |v: f64| v * hi as f64;
        let r = px(self.car_radius);
        let (cx, cy) = (px(centre[0]), px(centre[1]));
        let lo = |c: f64| ((c - r).floor().max(0.0)) as usize;
        let up = |c: f64| ((c + r).ceil().max(0.0) as usize).min(hi);
        for y in lo(cy)..up(cy) {
            for x in lo(cx)..up(cx) {
                let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                if dx * dx + dy * dy <= r * r {
                    f(y, x);
                }
            }
        }
    }
}

/// Which pixels of a `hi × hi` image lie within `half_width` of the centre line.
fn tarmac_mask(track: &Track, hi: usize, half_width: f64) -> Vec<bool> {
    let line = centre_line(track, hi);
    let r2 = half_width * half_width;
    let centre = |i: usize| (i as f64 + 0.5) / hi as f64;
    // The pixels whose centres can lie within half_width of a coordinate, with a pixel to
    // spare on each side: each vertex tests only the square around it (a renderer is built
    // for every episode run, and testing every pixel against every vertex took most of that).
    let near = |c: f64| {
        let first = ((c - half_width) * hi as f64 - 1.5).floor().max(0.0) as usize;
        let end = ((c + half_width) * hi as f64 + 1.5).ceil().max(0.0) as usize;
        first..end.min(hi)
    };
    let mut mask = vec![false; hi * hi];
    for q in &line {
        for y in near(q[1]) {
            for x in near(q[0]) {
                let tarmac = &mut mask[y * hi + x];
                *tarmac = *tarmac || (centre(x) - q[0]).powi(2) + (centre(y) - q[1]).powi(2) <= r2;
            }
        }
    }
    mask
}

/// A dense polyline of the centre line for a `hi × hi` scene: pixels are tested against its
/// vertices, which are much closer together than a pixel.
fn centre_line(track: &Track, hi: usize) -> Vec<[f64; 2]> {
    let samples = 8 * hi;
    (0..samples).map(|i| track.point(i as f64 / samples as f64, 0.0)).collect()
}

/// Area-averages an `(size · scale)²` RGB image down to `size²`.
pub fn downscale(img: &[f32], size: usize, scale: usize) -> Vec<f32> {
    let hi = size * scale;
    let mut out = vec![0.0; size * size * 3];
    for y in 0..hi {
        for x in 0..hi {
            let dst = ((y / scale) * size + x / scale) * 3;
            for c in 0..3 {
                out[dst + c] += img[(y * hi + x) * 3 + c];
            }
        }
    }
    let weight = 1.0 / (scale * scale) as f32;
    out.iter_mut().for_each(|v| *v *= weight);
    out
}

fn fill_square(img: &mut [f32], size: usize, side: usize, colour: [f32; 3]) {
    for y in 0..side {
        for x in 0..side {
            img[(y * size + x) * 3..][..3].copy_from_slice(&colour);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tarmac_is_every_pixel_within_half_a_track_of_a_vertex_of_the_centre_line() {
        for (n_cars, lane_spacing, margin) in [(2, 0.07, 0.04), (3, 0.07, 0.04), (1, 0.07, 0.0), (4, 0.05, 0.2)] {
            let cfg = EnvConfig { n_cars, lane_spacing, track_margin: margin, ..EnvConfig::default() };
            let track = Track::new(&cfg.track);
            let half_width = cfg.max_lane_offset() + cfg.car_radius + cfg.track_margin;
            let hi = cfg.image_size * cfg.render_scale;
            let line = centre_line(&track, hi);
            let every_vertex: Vec<bool> = (0..hi * hi)
                .map(|i| {
                    let p = [((i % hi) as f64 + 0.5) / hi as f64, ((i / hi) as f64 + 0.5) / hi as f64];
                    line.iter().any(|q| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) <= half_width * half_width)
                })
                .collect();
            let mask = tarmac_mask(&track, hi, half_width);
            assert_eq!(mask, every_vertex, "{n_cars} cars, margin {margin}");
            let tarmac = mask.iter().filter(|&&t| t).count();
            assert!(tarmac > hi * hi / 20 && tarmac < hi * hi, "{tarmac} of {} pixels", hi * hi);
        }
    }

    #[test]
    fn observation_is_the_area_average_of_the_high_resolution_scene() {
        let cfg = EnvConfig::default();
        let track = Track::new(&cfg.track);
        let renderer = Renderer::new(&cfg, &track);
        let cars = [
            CarSprite { centre: track.point(0.3, -0.035), colour: [1.0, 0.0, 0.0] },
            CarSprite { centre: track.point(0.61, 0.035), colour: [0.0, 0.0, 1.0] },
        ];
        let mut obs = vec![0.0; 768];
        renderer.observe(&cars, Some([1.0, 0.0, 0.0]), &mut obs);
        let expected = downscale(&renderer.render_high(&cars, Some([1.0, 0.0, 0.0])), 16, 8);
        let max_diff = obs.iter().zip(&expected).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
        assert!(max_diff < 1e-5, "max difference {max_diff}");
    }
}
