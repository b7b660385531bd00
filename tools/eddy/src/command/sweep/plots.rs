//! The sweep's figures: polar plots of RMSE, energy and completion against the current's
//! direction (one curve per speed, one panel per controller), and for a seed axis the CDF of
//! each metric per controller.

use std::path::Path;

use crate::plot::{self, Line};

use super::summary::{seed_axis, Row};

/// The metrics whose spread over seeds is shown: key and axis label.
pub const SPREAD_METRICS: [(&str, &str); 4] = [
    ("rmse_m", "cross-track RMSE (m)"),
    ("max_cross_track_m", "max cross-track (m)"),
    ("e_total_j", "E_total (J)"),
    ("mission_time_s", "mission time (s)"),
];

/// A figure's value for a group of runs at one speed and direction.
type GroupValue = fn(&[&Row]) -> Option<f64>;

const DIRECTION: [&str; 2] = ["current_direction_deg", "current.direction_deg"];
const SPEED: [&str; 2] = ["current_speed_m_s", "current.speed_m_s"];

/// Draws the figures that the sweep's axes allow into `out`; returns their file names.
pub fn draw(out: &Path, axes: &[&str], rows: &[Row]) -> anyhow::Result<Vec<String>> {
    let mut files = Vec::new();
    let mut controllers: Vec<&str> = Vec::new();
    for r in rows {
        if !controllers.contains(&r.run.controller.as_str()) {
            controllers.push(&r.run.controller);
        }
    }
    if controllers.is_empty() {
        return Ok(files);
    }
    if let Some(direction) = axes.iter().copied().find(|k| DIRECTION.contains(k)) {
        let speed = axes.iter().copied().find(|k| SPEED.contains(k));
        let metrics: [(&str, &str, GroupValue); 3] = [
            ("rmse", "cross-track RMSE (m)", |g| mean(g.iter().filter_map(|r| r.number("rmse_m")))),
            ("energy", "E_total (J)", |g| mean(g.iter().filter_map(|r| r.number("e_total_j")))),
            ("completion", "fraction of runs that completed the mission", |g| {
                mean(g.iter().map(|r| if r.number("completed") == Some(1.0) { 1.0 } else { 0.0 }))
            }),
        ];
        for (file, label, value) in metrics {
            let name = format!("polar-{file}.png");
            let mut panels = Vec::new();
            for c in &controllers {
                let mine: Vec<&Row> = rows.iter().filter(|r| r.run.controller == *c).collect();
                let mut speeds: Vec<String> = Vec::new();
                for r in &mine {
                    let s = speed.and_then(|k| r.axis(k)).map_or_else(|| "base".into(), |v| v.to_string());
                    if !speeds.contains(&s) {
                        speeds.push(s);
                    }
                }
                let lines: Vec<(String, Vec<(f64, f64)>)> = speeds
                    .iter()
                    .map(|s| {
                        let at_speed: Vec<&Row> = mine
                            .iter()
                            .copied()
                            .filter(|r| {
                                speed.and_then(|k| r.axis(k)).map_or_else(|| "base".into(), |v| v.to_string()) == *s
                            })
                            .collect();
                        let mut dirs: Vec<f64> = at_speed.iter().filter_map(|r| r.axis(direction)?.as_f64()).collect();
                        dirs.sort_by(f64::total_cmp);
                        dirs.dedup();
                        let points = dirs
                            .iter()
                            .filter_map(|&d| {
                                let group: Vec<&Row> = at_speed
                                    .iter()
                                    .copied()
                                    .filter(|r| r.axis(direction).and_then(|v| v.as_f64()) == Some(d))
                                    .collect();
                                value(&group).map(|v| (d, v))
                            })
                            .collect();
                        let label = if speed.is_some() { format!("{s} m/s") } else { "current".into() };
                        (label, points)
                    })
                    .collect();
                panels.push((c.to_string(), lines));
            }
            let n = panels.len() as u32;
            let r_max = panels.iter().flat_map(|(_, l)| l).flat_map(|(_, p)| p).map(|p| p.1).fold(0.0, f64::max);
            plot::png(&out.join(&name), (560 * n, 620), |area| {
                for (cell, (title, lines)) in area.split_evenly((1, panels.len())).iter().zip(&panels) {
                    let lines: Vec<Line> = lines.iter().map(|(l, p)| Line { label: l, points: p.clone() }).collect();
                    plot::polar(cell, &format!("{title}: {label}"), &lines, r_max)?;
                }
                Ok(())
            })?;
            files.push(name);
        }
    }
    if seed_axis(axes).is_some() {
        let name = "spread.png".to_string();
        plot::png(&out.join(&name), (1400, 1000), |area| {
            for (cell, (key, label)) in area.split_evenly((2, 2)).iter().zip(SPREAD_METRICS) {
                let lines: Vec<Line> = controllers
                    .iter()
                    .map(|c| {
                        let mut v: Vec<f64> =
                            rows.iter().filter(|r| r.run.controller == *c).filter_map(|r| r.number(key)).collect();
                        v.sort_by(f64::total_cmp);
                        let n = v.len() as f64;
                        let points =
                            v.iter().enumerate().flat_map(|(i, &x)| [(x, i as f64 / n), (x, (i + 1) as f64 / n)]);
                        Line { label: c, points: points.collect() }
                    })
                    .collect();
                plot::xy(cell, &format!("CDF over seeds: {label}"), (label, "fraction of runs"), &lines)?;
            }
            Ok(())
        })?;
        files.push(name);
    }
    Ok(files)
}

fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}
