//! The telemetry row of `timeseries.csv`: one per control period, simulation quantities only, so
//! two runs of the same mission compare byte for byte. The in-process runner and the stack's
//! recorder both write through this, so their files agree.

use std::fmt::Write;

/// One control period of telemetry.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TelemetryRow {
    pub t: f64,
    /// True pose η and body velocity ν.
    pub eta: [f64; 6],
    pub nu: [f64; 6],
    /// Actuators standing at `t`: thrust (N), δ_s, δ_r (rad).
    pub thrust: f64,
    pub delta_s: f64,
    pub delta_r: f64,
    /// e_y against the active segment (m).
    pub cross_track: f64,
    pub segment: usize,
    /// True lumped disturbance d (Eq. 7) and its estimate d̂, earth-frame accelerations.
    pub d_true: [f64; 6],
    pub d_hat: [f64; 6],
    /// Adaptive weights of Eqs. (13)–(14) used this period.
    pub q_v: [f64; 6],
    pub r_weight: [f64; 3],
    /// The command sent for this period: thrust, δ_s, δ_r.
    pub command: [f64; 3],
    pub mpc_status: u32,
    pub sqp_iterations: u32,
    /// Bit flags: 1 failsafe (no MPC), 2 fallback (no observer), 4 observer input rejected.
    pub flags: u32,
    /// Observer generation in charge (changes at a hand-over).
    pub generation: u32,
    /// Cumulative energy E_total (J, Eq. 19) and steering effort E_steer (rad²·s, Eq. 18).
    pub e_total: f64,
    pub e_steer: f64,
}

/// The CSV header: `eddy maneuver`'s columns first, in its order.
pub fn header() -> String {
    let mut h = String::from("t,x,y,z,phi,theta,psi,u,v,w,p,q,r,delta_s,delta_r,thrust,cross_track_m,segment");
    let mut push = |name: &str, n: usize| {
        for i in 1..=n {
            let _ = write!(h, ",{name}_{i}");
        }
    };
    push("d_true", 6);
    push("d_hat", 6);
    push("q_v", 6);
    push("r_weight", 3);
    h.push_str(
        ",cmd_thrust,cmd_delta_s,cmd_delta_r,mpc_status,sqp_iterations,flags,generation,e_total_j,e_steer_rad2s",
    );
    h
}

impl TelemetryRow {
    /// Appends the row (no newline) to `out`. Floats use Rust's shortest round-trip form, so the
    /// file holds the exact values.
    pub fn write(&self, out: &mut String) {
        let _ = write!(out, "{}", self.t);
        let tail = [self.delta_s, self.delta_r, self.thrust, self.cross_track];
        for v in self.eta.iter().chain(&self.nu).chain(&tail) {
            let _ = write!(out, ",{v}");
        }
        let _ = write!(out, ",{}", self.segment);
        for v in self.d_true.iter().chain(&self.d_hat).chain(&self.q_v).chain(&self.r_weight).chain(&self.command) {
            let _ = write!(out, ",{v}");
        }
        let _ = write!(out, ",{},{},{},{}", self.mpc_status, self.sqp_iterations, self.flags, self.generation);
        let _ = write!(out, ",{},{}", self.e_total, self.e_steer);
    }
}

impl TelemetryRow {
    /// Reads a row written by [`TelemetryRow::write`] back, exactly.
    pub fn parse(line: &str) -> Result<Self, String> {
        let fields: Vec<&str> = line.trim_end().split(',').collect();
        let width = header().split(',').count();
        if fields.len() != width {
            return Err(format!("{} columns, expected {width}", fields.len()));
        }
        let mut it = fields.into_iter();
        let mut f =
            || -> Result<f64, String> { it.next().unwrap_or_default().parse::<f64>().map_err(|e| e.to_string()) };
        let mut row = TelemetryRow { t: f()?, ..Default::default() };
        for v in row.eta.iter_mut().chain(row.nu.iter_mut()) {
            *v = f()?;
        }
        row.delta_s = f()?;
        row.delta_r = f()?;
        row.thrust = f()?;
        row.cross_track = f()?;
        row.segment = f()? as usize;
        for v in row
            .d_true
            .iter_mut()
            .chain(&mut row.d_hat)
            .chain(&mut row.q_v)
            .chain(&mut row.r_weight)
            .chain(&mut row.command)
        {
            *v = f()?;
        }
        row.mpc_status = f()? as u32;
        row.sqp_iterations = f()? as u32;
        row.flags = f()? as u32;
        row.generation = f()? as u32;
        row.e_total = f()?;
        row.e_steer = f()?;
        Ok(row)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_starts_with_the_maneuver_columns_and_matches_the_row_width() {
        let h = header();
        assert!(h.starts_with("t,x,y,z,phi,theta,psi,u,v,w,p,q,r,delta_s,delta_r,thrust,"));
        let mut row = String::new();
        TelemetryRow { t: 0.1, ..Default::default() }.write(&mut row);
        assert_eq!(h.split(',').count(), row.split(',').count());
    }

    #[test]
    fn rows_parse_back_exactly() {
        let row = TelemetryRow {
            t: 12.35,
            eta: [1.0, -2.5, 50.0, 0.01, -0.02, 1.107],
            segment: 3,
            d_hat: [0.1 + 0.2; 6],
            mpc_status: 1,
            generation: 2,
            e_total: 1234.5,
            ..Default::default()
        };
        let mut line = String::new();
        row.write(&mut line);
        assert_eq!(TelemetryRow::parse(&line).unwrap(), row);
        assert!(TelemetryRow::parse("1,2,3").is_err());
    }

    #[test]
    fn floats_round_trip_exactly() {
        let v = 0.1 + 0.2;
        let mut row = String::new();
        TelemetryRow { t: v, ..Default::default() }.write(&mut row);
        let back: f64 = row.split(',').next().unwrap().parse().unwrap();
        assert_eq!(back.to_bits(), v.to_bits());
    }
}
