//! Waypoint guidance: the paper's path as a polyline in NED, segment switching, the cross-track
//! error e_y and the horizon's references η_ref, ν_ref.
//!
//! Switching rule: the active segment k (from waypoint k to k + 1) is left when the vehicle's
//! along-track coordinate on it passes the segment's end, i.e. when the vehicle crosses the line
//! through waypoint k + 1 perpendicular to the segment. Unlike an acceptance circle, this cannot
//! miss a waypoint when a cross current pushes the vehicle off the path. The mission is complete
//! when the vehicle passes the last waypoint that way.

use eddy_model::kinematics::wrap_angle;
use eddy_model::Remus100Params;
use nalgebra::{Vector2, Vector3, Vector6};

/// The reference at one prediction step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RefPoint {
    /// η_ref = [x, y, z, φ, θ, ψ] (NED m, rad).
    pub eta_ref: Vector6<f64>,
    /// ν_ref = [u, v, w, p, q, r] (body frame, m/s, rad/s).
    pub nu_ref: Vector6<f64>,
    /// Heading of the path at this point (rad): the horizontal position error is expressed in
    /// the path axes, e_along along it and e_cross (cross-track) to its starboard side.
    pub path_angle: f64,
}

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

    /// The point `s` metres along segment `k`'s line from its start, on past its end: (north,
    /// east) and the segment's course.
    pub fn point_on_line(&self, k: usize, s: f64) -> (Vector2<f64>, f64) {
        let (a, dir, _) = self.segment(k);
        (a + dir * s, dir[1].atan2(dir[0]))
    }

    /// The point `distance` metres along the polyline from `along` on segment `k`, continuing
    /// onto the following segments (and straight on past the last waypoint): (north, east) and
    /// the course there.
    pub fn point_ahead(&self, k: usize, along: f64, distance: f64) -> (Vector2<f64>, f64) {
        let (mut k, mut s) = (k, along + distance);
        loop {
            let (_, _, len) = self.segment(k);
            if s <= len || k + 1 == self.segments() {
                return self.point_on_line(k, s);
            }
            s -= len;
            k += 1;
        }
    }
}

/// Where the horizon's reference turns onto the next leg (a scenario's `[controller]`
/// `turns`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Turns {
    /// At the waypoint: the reference runs straight on along the active leg until the vehicle
    /// crosses the waypoint's switching line, so each line is flown to its end and the turn
    /// begins after the switch (`docs/departures.md`, 6.1).
    #[default]
    AtWaypoint,
    /// Within the horizon: the reference follows the polyline round the corner, so the MPC
    /// begins the turn before the waypoint (a lower cross-track RMSE, the line's end cut short).
    Ahead,
}

/// Guidance state: the active segment, the nominal speed and the roll it is flown at.
#[derive(Clone, Debug, PartialEq)]
pub struct Guidance {
    path: Path,
    /// Nominal speed U (m/s) through the water: the surge reference.
    speed: f64,
    /// φ_ref (rad): the trim roll of straight flight at U, where the propeller torque of the
    /// thrust −X_u|u| U² balances the righting moment. A level reference would make the MPC
    /// trade speed for roll (`docs/departures.md`, Section 6.1).
    roll: f64,
    turns: Turns,
    /// The most the horizon's heading reference leads the vehicle's heading per second of lead
    /// (rad/s); infinite: no bound (`docs/departures.md`, 6.1).
    heading_ramp: f64,
    active: usize,
    complete: bool,
}

impl Guidance {
    /// The guidance of `path` at `speed` for a vehicle of parameters `params`.
    pub fn new(path: Path, speed: f64, params: &Remus100Params) -> Self {
        let roll = params.trim_roll(-params.x_uu * speed * speed).unwrap_or(0.0);
        Self { path, speed, roll, turns: Turns::default(), heading_ramp: f64::INFINITY, active: 0, complete: false }
    }

    /// The same guidance turning onto each next leg as `turns` says.
    pub fn with_turns(self, turns: Turns) -> Self {
        Self { turns, ..self }
    }

    /// The same guidance with the horizon's heading reference leading the vehicle's heading by at
    /// most `rate` (rad/s) times the lead time: a turn asked of the MPC at a bounded rate, not
    /// as a step (infinite: no bound).
    pub fn with_heading_ramp(self, rate: f64) -> Self {
        Self { heading_ramp: rate, ..self }
    }

    /// Nominal speed U (m/s).
    pub fn speed(&self) -> f64 {
        self.speed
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

    /// Fills the horizon's references for a vehicle at `depth` (m) heading `heading` (rad) in the
    /// water's velocity `current` (earth frame, m/s; zero: still water). Point i (1-based) lies
    /// i · dt of progress ahead of the vehicle's projection on the path, on its course, at the
    /// trim roll, heading with the crab angle of [`crab`] (at most the heading ramp times i · dt
    /// from `heading`), with ν_ref = [U, 0, …] through the water (the
    /// MPC's velocity error is taken relative to the water it predicts with). Progress: at the
    /// ground speed made good along the path at the point before, so that the reference moves as
    /// fast as the vehicle can. Depth: from `depth` toward the path's at the glide angle of
    /// [`glide`].
    pub fn fill_reference(
        &self,
        here: &PathPosition,
        depth: f64,
        heading: f64,
        current: &Vector3<f64>,
        dt: f64,
        out: &mut [RefPoint],
    ) {
        let water = Vector2::new(current[0], current[1]);
        let nu_ref = Vector6::new(self.speed, 0.0, 0.0, 0.0, 0.0, 0.0);
        let (mut ahead, mut course) = (0.0, here.course);
        for (i, point) in out.iter_mut().enumerate() {
            ahead += crab(course, self.speed, &water).ground_speed * dt;
            let p;
            let from = here.along.max(0.0);
            (p, course) = match self.turns {
                Turns::AtWaypoint => self.path.point_on_line(here.segment, from + ahead),
                Turns::Ahead => self.path.point_ahead(here.segment, from, ahead),
            };
            let lead = dt * (i + 1) as f64;
            let heading = ramp(heading, crab(course, self.speed, &water).heading, self.heading_ramp * lead);
            let (z, pitch) = glide(depth, self.path.depth, self.speed, lead);
            *point = RefPoint {
                eta_ref: Vector6::new(p[0], p[1], z, self.roll, pitch, heading),
                nu_ref,
                path_angle: course,
            };
        }
    }
}

/// The heading `to`, or the one at most `max` (rad) from `from` on the shorter way round.
fn ramp(from: f64, to: f64, max: f64) -> f64 {
    let turn = wrap_angle(to - from);
    if turn.abs() <= max {
        to
    } else {
        from + max.copysign(turn)
    }
}

/// Glide angle of a depth change (rad): 15°, inside Table 2's 20° pitch limit.
const GLIDE: f64 = 15.0 * std::f64::consts::PI / 180.0;

/// The depth and pitch references `t` seconds ahead for a vehicle at `depth` that changes to
/// `target` gliding at 15° at `speed`: the depth moves at speed · sin 15° until it reaches the
/// target, the pitch is −15° while diving (+15° while climbing), level after. A step to the
/// target instead (the vehicle starts at the surface, 50 m above the path) makes the depth error
/// outweigh everything else in the cost: the MPC then spends heading and roll on diving.
pub fn glide(depth: f64, target: f64, speed: f64, t: f64) -> (f64, f64) {
    let reach = speed * GLIDE.sin() * t;
    let change = target - depth;
    if change.abs() <= reach {
        (target, 0.0)
    } else {
        (depth + reach.copysign(change), -GLIDE.copysign(change))
    }
}

/// Largest crab angle |β| the guidance asks for (rad): past it the cross current wins.
const MAX_CRAB: f64 = 75.0 * std::f64::consts::PI / 180.0;
/// Smallest progress along the path the reference assumes, as a fraction of U: against a
/// current the vehicle cannot stem, the reference still moves ahead.
const MIN_PROGRESS: f64 = 0.1;

/// A heading that makes good a course in a current.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crab {
    /// ψ (rad).
    pub heading: f64,
    /// Ground speed along the course (m/s).
    pub ground_speed: f64,
}

/// The heading ψ whose water-relative velocity at `speed` U makes the ground velocity lie along
/// `course` χ in the current `water` [V_N, V_E]: with V_cross the current's component to
/// starboard of the course and V_along along it, sin β = V_cross / U (|β| ≤ 75°), ψ = χ − β,
/// and the ground speed made good U cos β + V_along (at least 0.1 U).
pub fn crab(course: f64, speed: f64, water: &Vector2<f64>) -> Crab {
    let (s, c) = course.sin_cos();
    let (along, cross) = (c * water[0] + s * water[1], c * water[1] - s * water[0]);
    let beta = (cross / speed).clamp(-MAX_CRAB.sin(), MAX_CRAB.sin()).asin();
    Crab { heading: course - beta, ground_speed: (speed * beta.cos() + along).max(MIN_PROGRESS * speed) }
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
        let mut g = Guidance::new(l_path(), 2.0, &Remus100Params::default());
        assert_eq!(g.update(&Vector2::new(99.0, 30.0)).segment, 0);
        // Off the path by 30 m, but past the first waypoint's perpendicular.
        assert_eq!(g.update(&Vector2::new(100.5, 30.0)).segment, 1);
        assert!(!g.complete());
        g.update(&Vector2::new(100.0, 100.2));
        assert!(g.complete());
    }

    #[test]
    fn references_turn_ahead_along_the_polyline_around_corners() {
        let g = Guidance::new(l_path(), 2.0, &Remus100Params::default()).with_turns(Turns::Ahead);
        let here = g.path().locate(0, &Vector2::new(98.0, 1.0));
        let mut refs = vec![RefPoint { eta_ref: Vector6::zeros(), nu_ref: Vector6::zeros(), path_angle: 0.0 }; 3];
        g.fill_reference(&here, 50.0, 0.0, &Vector3::zeros(), 1.0, &mut refs);
        assert!((refs[0].eta_ref[0] - 100.0).abs() < 1e-12 && refs[0].eta_ref[1].abs() < 1e-12);
        assert!((refs[2].eta_ref[0] - 100.0).abs() < 1e-12 && (refs[2].eta_ref[1] - 4.0).abs() < 1e-12);
        assert!((refs[2].path_angle - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(refs[1].eta_ref[2], 50.0);
        assert_eq!(refs[1].nu_ref[0], 2.0);
    }

    #[test]
    fn references_run_straight_on_past_the_waypoint_until_the_switch() {
        let g = Guidance::new(l_path(), 2.0, &Remus100Params::default());
        let here = g.path().locate(0, &Vector2::new(98.0, 1.0));
        let mut refs = vec![RefPoint { eta_ref: Vector6::zeros(), nu_ref: Vector6::zeros(), path_angle: 0.0 }; 3];
        g.fill_reference(&here, 50.0, 0.0, &Vector3::zeros(), 1.0, &mut refs);
        for (i, r) in refs.iter().enumerate() {
            let north = 98.0 + 2.0 * (i + 1) as f64;
            assert!((r.eta_ref[0] - north).abs() < 1e-12 && r.eta_ref[1].abs() < 1e-12, "{i}: {:?}", r.eta_ref);
            assert_eq!((r.path_angle, r.eta_ref[5]), (0.0, 0.0), "{i}: the first leg's course");
        }
    }

    #[test]
    fn after_a_switch_the_heading_reference_ramps_from_the_vehicles_heading() {
        let rate = 10f64.to_radians();
        let mut g = Guidance::new(l_path(), 2.0, &Remus100Params::default()).with_heading_ramp(rate);
        let here = g.update(&Vector2::new(100.5, 0.0)); // past the corner: the leg toward east
        assert_eq!(here.segment, 1);
        let mut refs = vec![RefPoint { eta_ref: Vector6::zeros(), nu_ref: Vector6::zeros(), path_angle: 0.0 }; 12];
        g.fill_reference(&here, 50.0, 0.0, &Vector3::zeros(), 1.0, &mut refs);
        for (i, r) in refs.iter().enumerate() {
            let lead = (i + 1) as f64;
            let expected = (rate * lead).min(std::f64::consts::FRAC_PI_2);
            assert!((r.eta_ref[5] - expected).abs() < 1e-12, "{i}: {} against {expected}", r.eta_ref[5]);
            assert!((r.path_angle - std::f64::consts::FRAC_PI_2).abs() < 1e-12, "{i}: the positions stay on the leg");
        }
        // Across ±π the ramp turns the short way: heading 170°, the leg's course −170°.
        assert!((ramp(170f64.to_radians(), -170f64.to_radians(), rate) - 180f64.to_radians()).abs() < 1e-12);
        // Within the ramp the leg's heading is taken as it is.
        assert_eq!(ramp(0.1, 0.15, rate), 0.15);
    }

    #[test]
    fn bad_paths_are_rejected() {
        assert!(Path::from_east_north(&[(0.0, 0.0)], 50.0).is_err());
        assert!(Path::from_east_north(&[(0.0, 0.0), (0.0, 0.0)], 50.0).is_err());
        assert!(Path::from_east_north(&[(0.0, 0.0), (f64::NAN, 1.0)], 50.0).is_err());
    }
}
