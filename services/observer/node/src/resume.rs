//! The text form of `--resume-file`: the estimate to resume from and, optionally, the
//! measurement of its cycle.

use eddy_shared_types::{Estimate, Measurement};

/// An estimate as text, one field a line: `seq sim_time_s generation kind` then z1, z2, z3,
/// d_hat and d_hat_filter (six numbers each), then rejected_inputs; with `at`, then the
/// measurement: `seq sim_time_s`, eta, nu (six numbers each) and the actuators (three).
/// Numbers are written in Rust's shortest round-trip form, so they read back to the bit.
pub fn resume_text(e: &Estimate, at: Option<&Measurement>) -> String {
    let mut text = format!(
        "{} {:e} {} {}\n{}\n{}\n{}\n{}\n{}\n{}\n",
        e.header.seq,
        e.header.sim_time_s,
        e.header.generation,
        e.kind,
        numbers(&e.z1),
        numbers(&e.z2),
        numbers(&e.z3),
        numbers(&e.d_hat),
        numbers(&e.d_hat_filter),
        e.rejected_inputs
    );
    if let Some(m) = at {
        text += &format!(
            "{} {:e}\n{}\n{}\n{}\n",
            m.header.seq,
            m.header.sim_time_s,
            numbers(&m.eta),
            numbers(&m.nu),
            numbers(&m.actuators)
        );
    }
    text
}

fn numbers(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:e}")).collect::<Vec<_>>().join(" ")
}

/// Reads [`resume_text`] back; every number must be finite. (Not `Sample::validate`: its
/// plausibility ranges are for sensor values, and an observer's state, e.g. an unwrapped
/// angle, may leave them while being what the predecessor published.)
pub fn parse_resume(text: &str) -> Result<(Estimate, Option<Measurement>), String> {
    let mut words = Words(text.split_whitespace());
    let mut e = Estimate::default();
    e.header.seq = words.parse("seq")?;
    e.header.sim_time_s = words.parse("sim_time_s")?;
    e.header.generation = words.parse("generation")?;
    e.kind = words.parse("kind")?;
    for (name, v) in [
        ("z1", &mut e.z1),
        ("z2", &mut e.z2),
        ("z3", &mut e.z3),
        ("d_hat", &mut e.d_hat),
        ("d_hat_filter", &mut e.d_hat_filter),
    ] {
        words.fill(name, v)?;
    }
    e.rejected_inputs = words.parse("rejected_inputs")?;
    let numbers =
        [e.header.sim_time_s].into_iter().chain(e.z1).chain(e.z2).chain(e.z3).chain(e.d_hat).chain(e.d_hat_filter);
    finite(numbers)?;
    if words.0.clone().next().is_none() {
        return Ok((e, None));
    }
    let mut m = Measurement::default();
    m.header.seq = words.parse("measurement seq")?;
    m.header.sim_time_s = words.parse("measurement sim_time_s")?;
    words.fill("eta", &mut m.eta)?;
    words.fill("nu", &mut m.nu)?;
    words.fill("actuators", &mut m.actuators)?;
    finite([m.header.sim_time_s].into_iter().chain(m.eta).chain(m.nu).chain(m.actuators))?;
    if m.header.seq != e.header.seq {
        return Err(format!("the measurement is of cycle {}, the estimate of cycle {}", m.header.seq, e.header.seq));
    }
    Ok((e, Some(m)))
}

struct Words<'a>(std::str::SplitWhitespace<'a>);

impl Words<'_> {
    fn parse<T: std::str::FromStr<Err: std::fmt::Display>>(&mut self, what: &str) -> Result<T, String> {
        let word = self.0.next().ok_or_else(|| format!("{what} is missing"))?;
        word.parse().map_err(|err| format!("{what}: {err}"))
    }

    fn fill(&mut self, what: &str, v: &mut [f64]) -> Result<(), String> {
        for x in v.iter_mut() {
            *x = self.parse(what)?;
        }
        Ok(())
    }
}

fn finite(mut numbers: impl Iterator<Item = f64>) -> Result<(), String> {
    if numbers.any(|x| !x.is_finite()) {
        return Err("a value is not finite".to_owned());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pair_reads_back_to_the_bit() {
        let mut e = Estimate::default();
        e.header.seq = 41;
        e.z3 = [0.1, -2.0 / 3.0, 1e-300, 5.0, 0.0, -7.25];
        let mut m = Measurement::default();
        m.header.seq = 41;
        m.eta = [1.0 / 3.0, 2.0, 3.0, 0.1, 0.2, 7.0];
        m.actuators = [10.0, -0.1, 0.2];
        assert_eq!(parse_resume(&resume_text(&e, Some(&m))), Ok((e, Some(m))));
        assert_eq!(parse_resume(&resume_text(&e, None)), Ok((e, None)));
        m.header.seq = 40;
        assert!(parse_resume(&resume_text(&e, Some(&m))).unwrap_err().contains("cycle 40"));
    }
}
