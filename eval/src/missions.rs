//! `ma-agent eval --scenario missions` (issue 11): random multi-waypoint missions flown
//! in-process, the way `eval` flies single goals (`eval`: the guidance core on the
//! simulator's velocity control system and noisy estimate, 100 Hz physics, 20 Hz
//! decisions, the paper's disturbances per seed).
//!
//! Each seed: from hover at the origin, 3-6 waypoints with legs of 5-60 m in random
//! directions, acceptance radius 1 m, no hold; the last is reached in hover. Policies:
//! `robust` and `nominal` passing through the intermediate waypoints (the agent's default),
//! `robust-stop` stopping at each (`ma-agent fly --stop-at-waypoints`), `wpnav` (the
//! ArduPilot-like baseline, `agent::wpnav`) and `pursuit`; with `--pass-tables` also
//! `robust-pass`, each mission with its own pass-through tables (`agent::pass_tables`).
//! Per flight: the mission time, the worst miss (the true position's closest approach to
//! each waypoint on its pass: while it was active, and after the agent declared it
//! reached for as long as the vehicle still closed on it; a waypoint is missed beyond its
//! radius), and the
//! predicted time (the sum of the table's time-to-go at each leg's start).

use crate::scenarios::{start, stats, to_estimate, velocity_command, Case, Trace, CONTROL_DT_S};
use crate::stats::{mean_difference_ci, wilcoxon};
use agent::guidance::{Activity, Guidance, Leg};
use agent::wpnav::WpnavParams;
use anyhow::{Context, Result};
use automaton::plan::Goal;
use automaton::{Library, Policy};
use rayon::prelude::*;
use serde::Serialize;
use simulator::autopilot::VelocityCommand;
use simulator::disturbance::DisturbanceConfig;
use simulator::model::DT_S;
use std::fmt::Write;
use std::path::Path;

/// Altitude of the missions, m.
const ALT_M: f64 = 20.0;
/// A mission not finished in this much flight time counts as failed, s.
pub const MAX_MISSION_S: f64 = 400.0;
/// Acceptance radius of every waypoint, m.
pub const RADIUS_M: f64 = 1.0;

/// One random mission.
#[derive(Clone, Debug)]
pub struct MissionCase {
    pub seed: u64,
    pub waypoints: Vec<Goal>,
    pub disturbances: DisturbanceConfig,
}

/// One flight of the report's CSV.
#[derive(Clone, Debug, Serialize)]
pub struct MissionRow {
    pub seed: u64,
    pub policy: String,
    pub waypoints: usize,
    pub length_m: f64,
    pub reached: bool,
    pub mission_time_s: f64,
    pub predicted_time_s: f64,
    pub worst_miss_m: f64,
}

/// Seeded random missions: 3-6 waypoints, legs 5-60 m, radius [`RADIUS_M`].
pub fn mission_cases(seeds: u64) -> Vec<MissionCase> {
    use rand::{Rng, SeedableRng};
    (1..=seeds)
        .map(|seed| {
            let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed ^ 0x6d69_7373);
            let n = rng.random_range(3..=6);
            let (mut north, mut east) = (0.0, 0.0);
            let waypoints = (0..n)
                .map(|_| {
                    let d = 5.0 + 55.0 * rng.random::<f64>();
                    let b = std::f64::consts::TAU * rng.random::<f64>();
                    north += d * b.cos();
                    east += d * b.sin();
                    Goal {
                        north_m: north,
                        east_m: east,
                        radius_m: RADIUS_M,
                    }
                })
                .collect();
            let w = rng.random::<f64>();
            let from = std::f64::consts::TAU * rng.random::<f64>();
            MissionCase {
                seed,
                waypoints,
                disturbances: crate::scenarios::paper_disturbances(w, from),
            }
        })
        .collect()
}

/// Flies one mission; `policy` None flies a baseline: `name` "wpnav" the ArduPilot-like
/// one, else pursuit.
pub fn fly_mission(
    case: &MissionCase,
    lib: &Library,
    policy: Option<&Policy>,
    name: &str,
    pass_through: bool,
) -> Result<MissionRow> {
    let legs = legs_of(case, pass_through);
    let g = match policy {
        Some(p) => Guidance::new(p, lib, legs, CONTROL_DT_S),
        None if name == "wpnav" => Guidance::wpnav(lib, legs, CONTROL_DT_S, WpnavParams::default()),
        None => Guidance::pursuit(lib, legs, CONTROL_DT_S),
    };
    fly_legs(case, lib, g, name, None)
}

fn legs_of(case: &MissionCase, pass_through: bool) -> Vec<Leg> {
    case.waypoints
        .iter()
        .map(|w| Leg {
            north_m: w.north_m,
            east_m: w.east_m,
            alt_m: ALT_M,
            radius_m: w.radius_m,
            hold_s: 0.0,
            pass_through,
        })
        .collect()
}

/// Flies a mission with a ready guidance core.
fn fly_legs(
    case: &MissionCase,
    lib: &Library,
    mut g: Guidance<'_>,
    name: &str,
    mut trace: Option<&mut Trace>,
) -> Result<MissionRow> {
    let start_case = Case {
        seed: case.seed,
        start_heading_rad: 0.0,
        start_trim: lib.hover,
        goal: case.waypoints[0],
        disturbances: case.disturbances,
    };
    let mut lp = start(&start_case, lib)?;
    let per = (CONTROL_DT_S / DT_S).round() as usize;
    let mut cmd = VelocityCommand {
        h_m: ALT_M,
        ..Default::default()
    };
    let mut passes = PassMeter::new(&case.waypoints);
    let mut active = 0;
    let mut predicted = 0.0;
    let mut done_at = None;
    for k in 0..(MAX_MISSION_S / DT_S) as usize {
        if k % per == 0 {
            let est = to_estimate(lp.sim.time_s, &lp.est);
            let out = g.step(&est);
            if let Some(t) = trace.as_deref_mut() {
                t.record(lib, &est, &out);
            }
            if let Some(r) = out.reached {
                predicted += r.predicted_time_s;
            }
            if out.activity == Activity::Done {
                done_at = Some(lp.sim.time_s);
                break;
            }
            active = out.leg;
            cmd = velocity_command(&out.setpoint);
        }
        lp.step(&cmd);
        let p = lp.sim.state.pos();
        passes.observe(active, p[0], p[1]);
    }
    let mut length_m = 0.0;
    let mut last = (0.0, 0.0);
    for w in &case.waypoints {
        length_m += (w.north_m - last.0).hypot(w.east_m - last.1);
        last = (w.north_m, w.east_m);
    }
    Ok(MissionRow {
        seed: case.seed,
        policy: name.into(),
        waypoints: case.waypoints.len(),
        length_m,
        reached: done_at.is_some(),
        mission_time_s: done_at.unwrap_or(f64::NAN),
        predicted_time_s: predicted,
        worst_miss_m: passes.worst_m(),
    })
}

/// The robust and nominal pass-through families' members these missions use, built on
/// first use (cached).
pub fn families(
    lib: &Library,
    nominal: &Policy,
    robust: &Policy,
    cases: &[MissionCase],
) -> Result<(agent::pass_tables::Family, agent::pass_tables::Family)> {
    let legs: Vec<Vec<Leg>> = cases.iter().map(|c| legs_of(c, true)).collect();
    let family = |base: &Policy, name: &str| {
        agent::pass_tables::Family::for_missions(
            lib,
            base,
            legs.iter().map(Vec::as_slice),
            &mut |k, n, bin| {
                eprintln!(
                    "ma-agent eval: building {name} pass-through family member {k} (next {:.0} m, turn {:.0} deg) \
                     of the {n} these missions use (first use, cached)...",
                    bin.next_m(),
                    bin.turn_rad().to_degrees()
                )
            },
        )
    };
    Ok((family(robust, "robust")?, family(nominal, "nominal")?))
}

/// `eval --scenario missions --trace SEED`: flies one mission with each policy (the
/// pass-through family's first when `family` is given) and returns the decision traces.
pub fn trace(
    seed: u64,
    lib: &Library,
    nominal: &Policy,
    robust: &Policy,
    pass_family: bool,
) -> Result<String> {
    let case = mission_cases(seed.max(1))
        .pop()
        .context("no mission case")?;
    let families = if pass_family {
        Some(families(lib, nominal, robust, std::slice::from_ref(&case))?)
    } else {
        None
    };
    let mut out = String::new();
    let _ = write!(out, "missions seed {seed}: waypoints");
    for w in &case.waypoints {
        let _ = write!(out, " ({:.1}, {:.1})", w.north_m, w.east_m);
    }
    let _ = writeln!(
        out,
        ", radius {RADIUS_M} m, wind {:?} m/s",
        case.disturbances.wind_ned_m_s
    );
    let legs = legs_of(&case, true);
    let mut flights: Vec<(&str, Guidance<'_>)> = Vec::new();
    if let Some((fr, fn_)) = &families {
        flights.push((
            "robust-family",
            Guidance::new(robust, lib, legs.clone(), CONTROL_DT_S)
                .with_pass_tables(fr.for_legs(&legs))
                .with_pass_choices(fr.choices_for(&legs)),
        ));
        flights.push((
            "nominal-family",
            Guidance::new(nominal, lib, legs.clone(), CONTROL_DT_S)
                .with_pass_tables(fn_.for_legs(&legs))
                .with_pass_choices(fn_.choices_for(&legs)),
        ));
    }
    flights.push((
        "robust",
        Guidance::new(robust, lib, legs.clone(), CONTROL_DT_S),
    ));
    flights.push((
        "wpnav",
        Guidance::wpnav(lib, legs.clone(), CONTROL_DT_S, WpnavParams::default()),
    ));
    for (name, g) in flights {
        let mut t = Trace::default();
        let row = fly_legs(&case, lib, g, name, Some(&mut t))?;
        let _ = writeln!(
            out,
            "\n## {name}: finished {} in {:.2} s (predicted {:.2} s), worst miss {:.2} m\n{}",
            row.reached, row.mission_time_s, row.predicted_time_s, row.worst_miss_m, t.text
        );
    }
    Ok(out)
}

/// Runs the scenario and writes `DIR/missions.csv` and `DIR/missions.md`.
pub fn run(
    lib: &Library,
    nominal: &Policy,
    robust: &Policy,
    seeds: u64,
    pass_tables: bool,
    pass_family: bool,
    out: &Path,
) -> Result<Vec<MissionRow>> {
    let cases = mission_cases(seeds);
    let families = if pass_family {
        Some(families(lib, nominal, robust, &cases)?)
    } else {
        None
    };
    let t0 = std::time::Instant::now();
    let rows: Vec<MissionRow> = cases
        .par_iter()
        .map(|c| -> Result<Vec<MissionRow>> {
            let mut rows = Vec::new();
            if let Some((fr, fn_)) = &families {
                let legs = legs_of(c, true);
                for (family, base, name) in [
                    (fr, robust, "robust-family"),
                    (fn_, nominal, "nominal-family"),
                ] {
                    let g = Guidance::new(base, lib, legs.clone(), CONTROL_DT_S)
                        .with_pass_tables(family.for_legs(&legs))
                        .with_pass_choices(family.choices_for(&legs));
                    rows.push(fly_legs(c, lib, g, name, None)?);
                }
            }
            if pass_tables {
                let legs = legs_of(c, true);
                let tables = agent::pass_tables::build(lib, robust, &legs, false)?;
                let refs = tables.iter().map(Option::as_ref).collect();
                let g = Guidance::new(robust, lib, legs, CONTROL_DT_S).with_pass_tables(refs);
                rows.push(fly_legs(c, lib, g, "robust-pass", None)?);
            }
            rows.extend([
                fly_mission(c, lib, Some(robust), "robust", true)?,
                fly_mission(c, lib, Some(robust), "robust-stop", false)?,
                fly_mission(c, lib, Some(nominal), "nominal", true)?,
                fly_mission(c, lib, None, "pursuit", true)?,
                fly_mission(c, lib, None, "wpnav", true)?,
            ]);
            Ok(rows)
        })
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .flatten()
        .collect();
    let wall = t0.elapsed().as_secs_f64();
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut csv = String::from(
        "seed,policy,waypoints,length_m,reached,mission_time_s,predicted_time_s,worst_miss_m\n",
    );
    for r in &rows {
        let _ = writeln!(
            csv,
            "{},{},{},{:.2},{},{:.3},{:.3},{:.3}",
            r.seed,
            r.policy,
            r.waypoints,
            r.length_m,
            r.reached,
            r.mission_time_s,
            r.predicted_time_s,
            r.worst_miss_m
        );
    }
    std::fs::write(out.join("missions.csv"), csv).context("writing missions.csv")?;
    let md = report(&rows, seeds, wall);
    std::fs::write(out.join("missions.md"), md).context("writing missions.md")?;
    eprintln!(
        "ma-agent eval: {} mission flights in {wall:.1} s; wrote {}/missions.csv and missions.md",
        rows.len(),
        out.display()
    );
    Ok(rows)
}

fn report(rows: &[MissionRow], seeds: u64, wall_s: f64) -> String {
    let pick = |p: &str| rows.iter().filter(|r| r.policy == p).collect::<Vec<_>>();
    // A failed mission counts as MAX_MISSION_S in the paired tests.
    let times = |p: &str| {
        pick(p)
            .iter()
            .map(|r| {
                if r.reached {
                    r.mission_time_s
                } else {
                    MAX_MISSION_S
                }
            })
            .collect::<Vec<f64>>()
    };
    let mut md = format!(
        "# Scenario missions, {seeds} seeds\n\nRandom missions from hover at the origin: 3-6 waypoints, legs of 5-60 m \
         in random directions, {RADIUS_M} m acceptance radius, no hold, the last reached in hover; the paper's \
         disturbances per seed. `ma-agent eval --scenario missions --seeds {seeds}`. In-process flights, \
         {wall_s:.1} s on {} threads.\n\n\
         | policy | mission time mean (s) | sd | p95 | finished | missed a waypoint (worst miss > {RADIUS_M} m) | worst miss mean (m) | abs(predicted - flown) mean (s) |\n\
         |---|---|---|---|---|---|---|---|\n",
        rayon::current_num_threads()
    );
    for p in [
        "robust-family",
        "nominal-family",
        "robust-pass",
        "robust",
        "robust-stop",
        "nominal",
        "wpnav",
        "pursuit",
    ] {
        let rs = pick(p);
        if rs.is_empty() {
            continue;
        }
        let t: Vec<f64> = rs
            .iter()
            .filter(|r| r.reached)
            .map(|r| r.mission_time_s)
            .collect();
        let (m, sd, p95) = stats(&t);
        let missed = rs.iter().filter(|r| r.worst_miss_m > RADIUS_M).count();
        let miss: Vec<f64> = rs
            .iter()
            .map(|r| r.worst_miss_m)
            .filter(|x| x.is_finite())
            .collect();
        let err: Vec<f64> = rs
            .iter()
            .filter(|r| r.reached)
            .map(|r| (r.predicted_time_s - r.mission_time_s).abs())
            .collect();
        let _ = writeln!(
            md,
            "| {p} | {m:.2} | {sd:.2} | {p95:.2} | {}/{} | {missed} | {:.2} | {:.2} |",
            t.len(),
            rs.len(),
            stats(&miss).0,
            stats(&err).0
        );
    }
    md.push_str(
        "\nPaired by seed, one-sided Wilcoxon signed-rank test (as in the paper scenarios; a mission not \
         finished counts as 400 s), mean difference with a bootstrap 95 % interval:\n\n\
         | comparison | mean difference (s) [95 % CI] | pairs | p | verdict |\n|---|---|---|---|---|\n",
    );
    for (label, a, b) in [
        (
            "robust with the pass-through family faster than wpnav (ArduPilot-like)",
            "robust-family",
            "wpnav",
        ),
        (
            "pass-through family faster than the look-ahead (robust-family < robust)",
            "robust-family",
            "robust",
        ),
        (
            "robust-family faster than nominal-family",
            "robust-family",
            "nominal-family",
        ),
        (
            "family against each mission's own tables (robust-family < robust-pass)",
            "robust-family",
            "robust-pass",
        ),
        (
            "robust with pass-through tables faster than wpnav (ArduPilot-like)",
            "robust-pass",
            "wpnav",
        ),
        (
            "pass-through tables faster than the look-ahead (robust-pass < robust)",
            "robust-pass",
            "robust",
        ),
        (
            "robust faster than wpnav (ArduPilot-like)",
            "robust",
            "wpnav",
        ),
        ("robust faster than pursuit", "robust", "pursuit"),
        (
            "passing through faster than stopping (robust < robust-stop)",
            "robust",
            "robust-stop",
        ),
        ("robust faster than nominal", "robust", "nominal"),
    ] {
        let (ta, tb) = (times(a), times(b));
        if ta.is_empty() || tb.is_empty() {
            continue;
        }
        let t = wilcoxon(&ta, &tb);
        let (m, lo, hi) = mean_difference_ci(&ta, &tb, 2000, 1);
        let verdict = if t.p_less < 0.05 {
            "holds"
        } else if t.p_greater < 0.05 {
            "the opposite holds"
        } else {
            "not shown"
        };
        let _ = writeln!(
            md,
            "| {label} | {m:+.2} [{lo:+.2}, {hi:+.2}] | {} | {:.2e} | {verdict} |",
            t.n, t.p_less
        );
    }
    md.push_str(
        "\nThe predicted time of a mission is the sum of each leg's predicted time: the table's \
         time-to-go at the leg's start, a hover goal's for the hover tables (so passing through with \
         them flies shorter than predicted), and for a pass-through table its value less its terminal \
         cost at entry. `robust-pass` (with `--pass-tables`): each mission's own pass-through tables, \
         solved in memory. `robust-family` and `nominal-family` (with `--pass-family`): the \
         precomputed pass-through family (`cost_tables::passthrough::FamilyBin`: 4 next distances x 12 \
         turns, terminal from the hover table; per waypoint the member of the turn the vehicle's own \
         approach makes, `Guidance::with_pass_choices`), built once and cached. The worst miss is each \
         waypoint's true closest approach on its pass (while it is active, and after the agent's switch \
         while the vehicle still closes on it). `wpnav`: ArduPilot's AUTO as AC_WPNav and SCurve fly it \
         (`agent::wpnav`: jerk-limited \
         legs at WPNAV_SPEED 10 m/s, WPNAV_ACCEL 2.5 m/s^2, WPNAV_JERK 1 m/s^3, corners blended inside \
         WPNAV_RADIUS 2 m, so it passes 1 m radii outside by design). With the paper's 3 m/s library the \
         table policies fly at up to 3 m/s, wpnav at up to 10 m/s: compare with `--library envelope`.\n",
    );
    md
}

/// The true closest approach to each waypoint on its pass: while it is the active one, and
/// after the agent declared it reached for as long as the vehicle still closes on it (the
/// agent decides on an estimate, between telemetry samples; the pass's closest point can
/// come a moment later).
struct PassMeter<'w> {
    waypoints: &'w [Goal],
    closest_m: Vec<f64>,
    active: usize,
    closing: Option<usize>,
}

impl<'w> PassMeter<'w> {
    fn new(waypoints: &'w [Goal]) -> Self {
        PassMeter {
            waypoints,
            closest_m: vec![f64::INFINITY; waypoints.len()],
            active: 0,
            closing: None,
        }
    }

    /// The true position (north, east) while leg `active` is the agent's.
    fn observe(&mut self, active: usize, north_m: f64, east_m: f64) {
        if active != self.active {
            self.closing = Some(self.active);
            self.active = active;
        }
        let dist = |k: usize| {
            let w = &self.waypoints[k];
            (north_m - w.north_m).hypot(east_m - w.east_m)
        };
        if let Some(k) = self.closing {
            let d = dist(k);
            if d < self.closest_m[k] {
                self.closest_m[k] = d;
            } else {
                self.closing = None;
            }
        }
        if let Some(c) = self.closest_m.get(active).copied() {
            self.closest_m[active] = c.min(dist(active));
        }
    }

    fn worst_m(&self) -> f64 {
        self.closest_m.iter().copied().fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wp(north_m: f64, east_m: f64) -> Goal {
        Goal {
            north_m,
            east_m,
            radius_m: 1.0,
        }
    }

    #[test]
    fn a_pass_counts_its_closest_point_after_the_switch_but_not_a_later_return() {
        let wps = [wp(10.0, 0.0), wp(10.0, 20.0)];
        let mut m = PassMeter::new(&wps);
        // Flying north 0.5 m east of the first waypoint; the agent switches 1.2 m short.
        for k in 0..=88 {
            m.observe(0, f64::from(k) * 0.1, 0.5);
        }
        for k in 89..=120 {
            m.observe(1, f64::from(k) * 0.1, 0.5);
        }
        assert!((m.closest_m[0] - 0.5).abs() < 1e-9, "{:?}", m.closest_m);
        // Coming back over it on the next leg does not count.
        m.observe(1, 10.0, 0.0);
        assert!((m.closest_m[0] - 0.5).abs() < 1e-9);
        assert!((m.closest_m[1] - 19.5).abs() < 1e-9, "{:?}", m.closest_m);
        // A switch while already receding keeps the active leg's closest.
        let mut m = PassMeter::new(&wps);
        m.observe(0, 10.0, 0.3);
        m.observe(0, 10.5, 0.3);
        m.observe(1, 11.0, 0.3);
        assert!((m.closest_m[0] - 0.3).abs() < 1e-9);
        assert!(m.closing.is_none());
    }
}
