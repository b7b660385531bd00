//! Waypoint guidance: the paper's path as a polyline in NED, segment switching, the cross-track
//! error e_y and the horizon's references η_ref, ν_ref.
//!
//! Switching rule: the active segment k (from waypoint k to k + 1) is left when the vehicle's
//! along-track coordinate on it passes the segment's end, i.e. when the vehicle crosses the line
//! through waypoint k + 1 perpendicular to the segment. Unlike an acceptance circle, this cannot
//! miss a waypoint when a cross current pushes the vehicle off the path. The mission is complete
//! when the vehicle passes the last waypoint that way.

use nalgebra::{Vector2, Vector6};

use crate::RefPoint;

/// A horizontal path through waypoints at a constant depth.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    /// Waypoints in NED (north, east), m.
    waypoints: Vec<Vector2<f64>>,
    /// Depth reference z (m, positive down).
    pub depth: f64,
}

/// Where the vehicle stands relative to the active segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathPosition {
    /// Index of the active segment (waypoint `segment` to `segment + 1`).
    pub segment: usize,
    /// Along-track distance from the segment's start (m).
    pub along: f64,
    /// Cross-track error e_y: signed horizontal distance to the segment, positive to starboard
    /// of the path direction (m).
    pub cross_track: f64,
    /// The segment's course χ (rad, from north toward east).
    pub course: f64,
}

impl Path {
    /// A path from the paper's (East, North) waypoint list (in NED that is (y, x)).
    pub fn from_east_north(points: &[(f64, f64)], depth: f64) -> Result<Self, GuidanceError> {
        let waypoints: Vec<_> = points.iter().map(|&(e, n)| Vector2::new(n, e)).collect();
        if waypoints.len() < 2 {
            return Err(GuidanceError::TooFewWaypoints(waypoints.len()));
        }
        if let Some(i) = waypoints.windows(2).position(|w| (w[1] - w[0]).norm() < 1e-6) {
            return Err(GuidanceError::RepeatedWaypoint(i + 1));
        }
        if !waypoints.iter().all(|w| w.iter().all(|v| v.is_finite())) || !depth.is_finite() {
            return Err(GuidanceError::NonFinite);
        }
        Ok(Self { waypoints, depth })
    }

    pub fn waypoints(&self) -> &[Vector2<f64>] {
        &self.waypoints
    }

    pub fn segments(&self) -> usize {
        self.waypoints.len() - 1
    }

    /// Total length of the polyline (m).
    pub fn length(&self) -> f64 {
        self.waypoints.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
    }

    fn segment(&self, k: usize) -> (Vector2<f64>, Vector2<f64>, f64) {
        let (a, b) = (self.waypoints[k], self.waypoints[k + 1]);
        let len = (b - a).norm();
        (a, (b - a) / len, len)
    }

    /// The vehicle at horizontal position `pos` (north, east) relative to segment `k`.
    pub fn locate(&self, k: usize, pos: &Vector2<f64>) -> PathPosition {
        let (a, dir, _) = self.segment(k);
        let rel = pos - a;
        PathPosition {
            segment: k,
            along: rel.dot(&dir),
            cross_track: dir[0] * rel[1] - dir[1] * rel[0],
            course: dir[1].atan2(dir[0]),
        }
    }

    /// The point `distance` metres along the polyline from `along` on segment `k`, continuing
    /// onto the following segments (and straight on past the last waypoint): (north, east) and
    /// the course there.
    pub fn point_ahead(&self, k: usize, along: f64, distance: f64) -> (Vector2<f64>, f64) {
        let (mut k, mut s) = (k, along + distance);
        loop {
            let (a, dir, len) = self.segment(k);
            if s <= len || k + 1 == self.segments() {
                return (a + dir * s, dir[1].atan2(dir[0]));
            }
            s -= len;
            k += 1;
        }
    }
}

/// Guidance state: the active segment and the nominal speed.
#[derive(Clone, Debug, PartialEq)]
pub struct Guidance {
    path: Path,
    /// Nominal speed U (m/s): the surge reference and the rate at which the horizon's reference
    /// points advance along the path.
    pub speed: f64,
    active: usize,
    complete: bool,
}

impl Guidance {
    pub fn new(path: Path, speed: f64) -> Self {
        Self { path, speed, active: 0, complete: false }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// True once the vehicle has passed the last waypoint.
    pub fn complete(&self) -> bool {
        self.complete
    }

    /// Updates the active segment for the vehicle at `pos` (north, east) and returns where the
    /// vehicle stands on it.
    pub fn update(&mut self, pos: &Vector2<f64>) -> PathPosition {
        loop {
            let here = self.path.locate(self.active, pos);
            let (_, _, len) = self.path.segment(self.active);
            if here.along < len {
                return here;
            }
            if self.active + 1 == self.path.segments() {
                self.complete = true;
                return here;
            }
            self.active += 1;
        }
    }

    /// Fills the horizon's references: point i (1-based) lies U·i·dt ahead of the vehicle's
    /// projection on the path, at the path's depth and course, level, with ν_ref = [U, 0, …].
    pub fn fill_reference(&self, here: &PathPosition, dt: f64, out: &mut [RefPoint]) {
        let nu_ref = Vector6::new(self.speed, 0.0, 0.0, 0.0, 0.0, 0.0);
        for (i, point) in out.iter_mut().enumerate() {
            let ahead = self.speed * dt * (i + 1) as f64;
            let (p, course) = self.path.point_ahead(here.segment, here.along.max(0.0), ahead);
            *point = RefPoint {
                eta_ref: Vector6::new(p[0], p[1], self.path.depth, 0.0, 0.0, course),
                nu_ref,
                path_angle: course,
            };
        }
    }
}

/// Why a path cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GuidanceError {
    #[error("a path needs at least 2 waypoints, got {0}")]
    TooFewWaypoints(usize),
    #[error("waypoint {0} repeats the one before it")]
    RepeatedWaypoint(usize),
    #[error("waypoints and depth must be finite numbers")]
    NonFinite,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn l_path() -> Path {
        Path::from_east_north(&[(0.0, 0.0), (0.0, 100.0), (100.0, 100.0)], 50.0).unwrap()
    }

    #[test]
    fn cross_track_is_positive_to_starboard() {
        let path = l_path();
        // First segment heads north; east of it is starboard.
        let p = path.locate(0, &Vector2::new(40.0, 3.0));
        assert!((p.cross_track - 3.0).abs() < 1e-12);
        assert!((p.along - 40.0).abs() < 1e-12);
        assert!(p.course.abs() < 1e-12);
        // Second segment heads east; south of it is starboard.
        let q = path.locate(1, &Vector2::new(95.0, 50.0));
        assert!((q.cross_track - 5.0).abs() < 1e-12);
        assert!((q.course - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn segments_switch_when_passing_the_perpendicular_and_complete_at_the_end() {
        let mut g = Guidance::new(l_path(), 2.0);
        assert_eq!(g.update(&Vector2::new(99.0, 30.0)).segment, 0);
        // Off the path by 30 m, but past the first waypoint's perpendicular.
        assert_eq!(g.update(&Vector2::new(100.5, 30.0)).segment, 1);
        assert!(!g.complete());
        g.update(&Vector2::new(100.0, 100.2));
        assert!(g.complete());
    }

    #[test]
    fn references_advance_along_the_polyline_around_corners() {
        let g = Guidance::new(l_path(), 2.0);
        let here = g.path().locate(0, &Vector2::new(98.0, 1.0));
        let mut refs = vec![
            RefPoint { eta_ref: Vector6::zeros(), nu_ref: Vector6::zeros(), path_angle: 0.0 };
            3
        ];
        g.fill_reference(&here, 1.0, &mut refs);
        assert!((refs[0].eta_ref[0] - 100.0).abs() < 1e-12 && refs[0].eta_ref[1].abs() < 1e-12);
        assert!((refs[2].eta_ref[0] - 100.0).abs() < 1e-12 && (refs[2].eta_ref[1] - 4.0).abs() < 1e-12);
        assert!((refs[2].path_angle - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(refs[1].eta_ref[2], 50.0);
        assert_eq!(refs[1].nu_ref[0], 2.0);
    }

    #[test]
    fn bad_paths_are_rejected() {
        assert!(Path::from_east_north(&[(0.0, 0.0)], 50.0).is_err());
        assert!(Path::from_east_north(&[(0.0, 0.0), (0.0, 0.0)], 50.0).is_err());
        assert!(Path::from_east_north(&[(0.0, 0.0), (f64::NAN, 1.0)], 50.0).is_err());
    }
}
