//! The circuit: a rounded rectangle driven clockwise on screen, with per-corner speed limits.
//!
//! Positions along the circuit are *lap progress* in [0, 1): the fraction of the centre line's
//! length from the start line (the left end of the top straight). Every lane is an offset of
//! the centre line along its outward normal, and all lanes share the progress parametrisation,
//! so a velocity (a fraction of a lap per step) means the same on every lane. Image coordinates
//! are x to the right and y downwards, both in [0, 1].

use crate::config::TrackConfig;

/// One piece of the centre line.
#[derive(Debug, Clone)]
enum Shape {
    /// From `from` in the unit direction `dir`.
    Straight { from: [f64; 2], dir: [f64; 2] },
    /// A clockwise (on screen) arc around `centre`, starting at angle `start`.
    Arc { centre: [f64; 2], radius: f64, start: f64 },
}

#[derive(Debug, Clone)]
struct Segment {
    shape: Shape,
    /// Progress at which the segment starts.
    start: f64,
    /// Length in progress units.
    span: f64,
    /// Centre-line length in image units.
    length: f64,
}

/// A curve whose speed limit can be broken: a crash zone in progress units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitedCurve {
    pub start: f64,
    pub span: f64,
    /// Realised velocities above this crash.
    pub limit: f64,
}

#[derive(Debug, Clone)]
pub struct Track {
    segments: Vec<Segment>,
    curves: Vec<LimitedCurve>,
}

impl Track {
    /// Builds the rounded rectangle of `cfg`. The config is assumed validated
    /// (`TrackConfig::validate`): radii fit the sides.
    pub fn new(cfg: &TrackConfig) -> Self {
        let (x0, y0) = (0.5 - cfg.width / 2.0, 0.5 - cfg.height / 2.0);
        let (x1, y1) = (0.5 + cfg.width / 2.0, 0.5 + cfg.height / 2.0);
        let r: Vec<f64> = cfg.corners.iter().map(|c| c.radius).collect();
        use std::f64::consts::{FRAC_PI_2, PI};
        // Driving order: top straight, top-right corner, right straight, bottom-right, ...
        let shapes = [
            (Shape::Straight { from: [x0 + r[3], y0], dir: [1.0, 0.0] }, cfg.width - r[3] - r[0]),
            (Shape::Arc { centre: [x1 - r[0], y0 + r[0]], radius: r[0], start: -FRAC_PI_2 }, FRAC_PI_2 * r[0]),
            (Shape::Straight { from: [x1, y0 + r[0]], dir: [0.0, 1.0] }, cfg.height - r[0] - r[1]),
            (Shape::Arc { centre: [x1 - r[1], y1 - r[1]], radius: r[1], start: 0.0 }, FRAC_PI_2 * r[1]),
            (Shape::Straight { from: [x1 - r[1], y1], dir: [-1.0, 0.0] }, cfg.width - r[1] - r[2]),
            (Shape::Arc { centre: [x0 + r[2], y1 - r[2]], radius: r[2], start: FRAC_PI_2 }, FRAC_PI_2 * r[2]),
            (Shape::Straight { from: [x0, y1 - r[2]], dir: [0.0, -1.0] }, cfg.height - r[2] - r[3]),
            (Shape::Arc { centre: [x0 + r[3], y0 + r[3]], radius: r[3], start: PI }, FRAC_PI_2 * r[3]),
        ];
        let total: f64 = shapes.iter().map(|(_, len)| len).sum();
        let mut segments = Vec::with_capacity(shapes.len());
        let mut curves = Vec::new();
        let mut start = 0.0;
        for (i, (shape, length)) in shapes.into_iter().enumerate() {
            let span = length / total;
            if i % 2 == 1 {
                if let Some(limit) = cfg.corners[i / 2].speed_limit {
                    curves.push(LimitedCurve { start, span, limit });
                }
            }
            segments.push(Segment { shape, start, span, length });
            start += span;
        }
        Track { segments, curves }
    }

    /// The corners that have a speed limit, in driving order.
    pub fn limited_curves(&self) -> &[LimitedCurve] {
        &self.curves
    }

    /// Fraction of the lap inside limited curves.
    pub fn limited_fraction(&self) -> f64 {
        self.curves.iter().map(|c| c.span).sum()
    }

    /// Image-plane point at `progress` on the lane `offset` away from the centre line (outwards).
    pub fn point(&self, progress: f64, offset: f64) -> [f64; 2] {
        let p = progress.rem_euclid(1.0);
        let seg = self.segments.iter().rev().find(|s| s.start <= p).unwrap_or(&self.segments[0]);
        let along = (p - seg.start) / seg.span * seg.length;
        match seg.shape {
            Shape::Straight { from, dir } => {
                // Outward normal of a clockwise (on screen, y down) circuit.
                let normal = [dir[1], -dir[0]];
                [from[0] + along * dir[0] + offset * normal[0], from[1] + along * dir[1] + offset * normal[1]]
            }
            Shape::Arc { centre, radius, start } => {
                let angle = start + along / radius;
                let r = radius + offset;
                [centre[0] + r * angle.cos(), centre[1] + r * angle.sin()]
            }
        }
    }

    /// The tightest speed limit among the limited curves that a move of `distance` laps from
    /// `progress` touches, if any. A move that starts before a curve and ends beyond it still
    /// touches it: a step cannot jump over a curve.
    pub fn limit_on_move(&self, progress: f64, distance: f64) -> Option<f64> {
        let p = progress.rem_euclid(1.0);
        self.curves
            .iter()
            .filter(|c| {
                let inside = (p - c.start).rem_euclid(1.0) < c.span;
                let reaches = (c.start - p).rem_euclid(1.0) <= distance;
                inside || reaches
            })
            .map(|c| c.limit)
            .reduce(f64::min)
    }

    /// Whether a move at realised velocity `velocity`, covering `distance` laps from
    /// `progress`, crashes.
    pub fn crashes(&self, progress: f64, distance: f64, velocity: f64) -> bool {
        self.limit_on_move(progress, distance).is_some_and(|limit| velocity > limit)
    }

    /// Whether `progress` lies inside a limited curve.
    pub fn in_limited_curve(&self, progress: f64) -> bool {
        let p = progress.rem_euclid(1.0);
        self.curves.iter().any(|c| (p - c.start).rem_euclid(1.0) < c.span)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TrackConfig;

    fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
    }

    #[test]
    fn circuit_is_closed_and_continuous() {
        let track = Track::new(&TrackConfig::default());
        let n = 10_000;
        let mut max_jump: f64 = 0.0;
        for i in 0..n {
            let a = track.point(i as f64 / n as f64, 0.03);
            let b = track.point((i + 1) as f64 / n as f64, 0.03);
            max_jump = max_jump.max(dist(a, b));
        }
        // The outer lane is at most (1 + offset / smallest radius) longer than the centre line.
        assert!(max_jump < 2.0 * 3.0 / n as f64, "jump {max_jump}");
        assert!(dist(track.point(0.0, 0.0), track.point(1.0, 0.0)) < 1e-12);
    }

    #[test]
    fn progress_is_proportional_to_centre_line_length() {
        let cfg = TrackConfig::default();
        let track = Track::new(&cfg);
        let n = 100_000;
        let length: f64 = (0..n)
            .map(|i| dist(track.point(i as f64 / n as f64, 0.0), track.point((i + 1) as f64 / n as f64, 0.0)))
            .sum();
        let radii: f64 = cfg.corners.iter().map(|c| c.radius).sum();
        let expected = 2.0 * (cfg.width + cfg.height) - 2.0 * radii + std::f64::consts::FRAC_PI_2 * radii;
        assert!((length - expected).abs() < 1e-6, "{length} vs {expected}");
    }

    #[test]
    fn a_move_that_jumps_over_a_curve_touches_it() {
        let track = Track::new(&TrackConfig::default());
        let c = track.limited_curves()[0];
        let before = c.start - 0.01;
        assert_eq!(track.limit_on_move(before, 0.005), None);
        assert_eq!(track.limit_on_move(before, c.span + 0.05), Some(c.limit));
        assert_eq!(track.limit_on_move(c.start + c.span / 2.0, 0.0), Some(c.limit));
        assert!(track.crashes(before, 0.02, c.limit + 1e-9));
        assert!(!track.crashes(before, 0.02, c.limit));
        assert!(!track.crashes(before, 0.005, 1.0), "a move that stops short of the corner is safe at any speed");
    }
}
