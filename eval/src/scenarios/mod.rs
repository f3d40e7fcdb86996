//! `ma-agent eval`: the paper's experiment in-process (no sockets, simulated time), so that
//! hundreds of flights take a minute. The guidance core (`guidance`) drives the simulator's
//! velocity control system directly, at the agent's control rate, on the simulator's noisy
//! estimate; the physics runs at 100 Hz.
//!
//! For each seed (its own wind, turbulence, parameter spread and sensor noise):
//! - planned: the open-loop plan of each table policy (`automaton::plan`), mean parameters;
//! - open loop: that plan's command sequence replayed in the simulator without feedback; the
//!   miss distance at the plan's end;
//! - closed loop: nominal, robust and pursuit flights to hover in the target radius.

mod cases;
mod findings;
mod mavlink;

use agent::guidance::{Activity, Estimate, Guidance, Leg};
use anyhow::{Context, Result};
use automaton::plan::{plan, Goal, Plan};
use automaton::policy::Action;
use automaton::{Library, Policy, Pose};
pub use cases::{
    cases, paper_cases, paper_disturbances, random_cases, small_target_cases, wind_cases,
    SMALL_TARGET_DMAX_M, SMALL_TARGET_RADIUS_M,
};
use findings::findings;
pub use mavlink::{mavlink_report, mavlink_sample, MavlinkFlight};
use rayon::prelude::*;
use serde::Serialize;
use simulator::autopilot::{Gains, VelocityCommand};
use simulator::disturbance::DisturbanceConfig;
use simulator::model::{Model, DT_S};
use simulator::sensors::SensorConfig;
use simulator::sim::ClosedLoop;
use simulator::trim::{trim, TrimSpec};
use std::fmt::Write;
use std::path::Path;

/// One scenario run's start and goal.
#[derive(Clone, Copy, Debug)]
pub struct Case {
    pub seed: u64,
    pub start_heading_rad: f64,
    pub start_trim: usize,
    pub goal: Goal,
    pub disturbances: DisturbanceConfig,
}

/// One row of the report's CSV.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub scenario: String,
    pub seed: u64,
    pub policy: String,
    pub mode: String,
    pub reached: bool,
    pub arrival_time_s: f64,
    pub predicted_time_s: f64,
    pub final_error_m: f64,
    pub path_length_m: f64,
    pub reentries: u32,
}

/// A flown track for the figures: (east, north) points.
pub type TrackPoints = Vec<(f64, f64)>;

/// A plan, its open-loop execution, and that execution's track.
pub struct OpenLoop {
    pub planned: Row,
    pub open: Row,
    pub plan: Plan,
    pub track: TrackPoints,
}

const ALT_M: f64 = 20.0;
/// The control period every scenario flies (the agent's default `--rate` 20 Hz), s; the
/// policies are built for it.
pub const CONTROL_DT_S: f64 = 0.05;
const MAX_FLIGHT_S: f64 = 120.0;

/// A simulated vehicle at the start of a case, in trim `start_trim` of the library.
pub(crate) fn start(case: &Case, lib: &Library) -> Result<ClosedLoop> {
    let t = &lib.trims[case.start_trim];
    let nominal = Model::default();
    let tr = trim(
        &nominal,
        TrimSpec {
            u_m_s: t.u_cmd,
            v_m_s: t.v_cmd,
            r_rad_s: t.r_cmd,
        },
    )?;
    let mut s = tr.state;
    let (roll, pitch, _) = s.euler();
    s.set_attitude(roll, pitch, case.start_heading_rad);
    s.set_pos([0.0, 0.0, -ALT_M]);
    let mut lp = ClosedLoop::xcell_in_flight(
        s,
        &case.disturbances,
        case.disturbances.param_spread,
        SensorConfig::default(),
        Gains::default(),
        case.seed,
    );
    // Fly the start trim for a while, as the characterization did before each maneuver, so
    // the loops (integrators, turn lag) are settled; then move the vehicle back to the
    // origin and the start heading (the dynamics are invariant under that, section 3.1).
    let cmd = VelocityCommand {
        u_m_s: t.u_cmd,
        v_m_s: t.v_cmd,
        h_m: ALT_M,
        r_rad_s: t.r_cmd,
    };
    for _ in 0..(WARM_UP_S / DT_S) as usize {
        lp.step(&cmd);
    }
    let (_, _, yaw) = lp.sim.state.euler();
    let turn = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, case.start_heading_rad - yaw);
    let q = lp.sim.state.quat();
    lp.sim.state.set_quat(turn * q);
    lp.sim.state.set_pos([0.0, 0.0, -ALT_M]);
    lp.sim.time_s = 0.0;
    lp.ap.rotate_integrators(case.start_heading_rad - yaw);
    lp.restart_sensors();
    Ok(lp)
}

/// The guidance core's set-point as the velocity control system's command.
pub(crate) fn velocity_command(sp: &agent::guidance::Setpoint) -> VelocityCommand {
    VelocityCommand {
        u_m_s: sp.u_m_s,
        v_m_s: sp.v_m_s,
        h_m: sp.alt_m,
        r_rad_s: sp.r_rad_s,
    }
}

/// Flight in the start trim before a case starts, s.
const WARM_UP_S: f64 = 5.0;

pub(crate) fn to_estimate(sim_t: f64, e: &simulator::sensors::Estimate) -> Estimate {
    let (u, v) = e.vel_heading();
    Estimate {
        t_s: sim_t,
        north_m: e.pos_ned_m[0],
        east_m: e.pos_ned_m[1],
        alt_m: e.altitude_m(),
        heading_rad: e.yaw_rad,
        u_m_s: u,
        v_m_s: v,
        r_rad_s: e.heading_rate(),
    }
}

/// Horizontal distance from (north, east) to the goal, m.
fn miss_m(goal: &Goal, north_m: f64, east_m: f64) -> f64 {
    (north_m - goal.north_m).hypot(east_m - goal.east_m)
}

/// Tracks path length, target re-entries and the final error on the true state.
#[derive(Default)]
struct Track {
    length_m: f64,
    last: Option<(f64, f64)>,
    inside: bool,
    entries: u32,
    /// Every 10th point as (east, north), for the figures.
    points: Vec<(f64, f64)>,
    n: usize,
}

impl Track {
    fn add(&mut self, n: f64, e: f64, goal: &Goal) {
        if self.n % 10 == 0 {
            self.points.push((e, n));
        }
        self.n += 1;
        if let Some((pn, pe)) = self.last {
            self.length_m += (n - pn).hypot(e - pe);
        }
        self.last = Some((n, e));
        let inside = miss_m(goal, n, e) <= goal.radius_m;
        if inside && !self.inside {
            self.entries += 1;
        }
        self.inside = inside;
    }
}

/// A closed-loop flight; `policy` None flies the pursuit baseline.
pub fn closed_loop(
    case: &Case,
    lib: &Library,
    policy: Option<&Policy>,
    name: &str,
    scenario: &str,
) -> Result<(Row, TrackPoints)> {
    closed_loop_traced(case, lib, policy, name, scenario, None)
}

/// A decision trace: one line per change of activity (coasting in the same trim, or the
/// same maneuver, is one line).
#[derive(Default)]
pub struct Trace {
    pub text: String,
    last: String,
}

/// [`closed_loop`], writing one line per decision change to `trace` (for `eval --trace`).
pub fn closed_loop_traced(
    case: &Case,
    lib: &Library,
    policy: Option<&Policy>,
    name: &str,
    scenario: &str,
    mut trace: Option<&mut Trace>,
) -> Result<(Row, TrackPoints)> {
    let mut lp = start(case, lib)?;
    let leg = Leg {
        north_m: case.goal.north_m,
        east_m: case.goal.east_m,
        alt_m: ALT_M,
        radius_m: case.goal.radius_m,
        hold_s: 0.0,
        pass_through: false,
    };
    let mut g = match policy {
        Some(p) => Guidance::new(p, lib, vec![leg], CONTROL_DT_S),
        None => Guidance::pursuit(lib, vec![leg], CONTROL_DT_S),
    };
    let per = (CONTROL_DT_S / DT_S).round() as usize;
    let mut cmd = VelocityCommand {
        h_m: ALT_M,
        ..Default::default()
    };
    let mut track = Track::default();
    let mut predicted = f64::NAN;
    let mut result = None;
    let steps = (MAX_FLIGHT_S / DT_S) as usize;
    for k in 0..steps {
        if k % per == 0 {
            let est = to_estimate(lp.sim.time_s, &lp.est);
            let out = g.step(&est);
            if let Some(t) = trace.as_deref_mut() {
                t.record(lib, &est, &out);
            }
            if predicted.is_nan() {
                predicted = out.time_to_go_s;
            }
            if let Some(r) = out.reached {
                result = Some(r);
            }
            if out.activity == Activity::Done {
                break;
            }
            cmd = velocity_command(&out.setpoint);
        }
        lp.step(&cmd);
        let p = lp.sim.state.pos();
        track.add(p[0], p[1], &case.goal);
    }
    let p = lp.sim.state.pos();
    let err = miss_m(&case.goal, p[0], p[1]);
    let row = Row {
        scenario: scenario.into(),
        seed: case.seed,
        policy: name.into(),
        mode: "closed_loop".into(),
        reached: result.is_some(),
        arrival_time_s: result.map_or(f64::NAN, |r| r.flown_time_s),
        predicted_time_s: result.map_or(predicted, |r| r.predicted_time_s),
        final_error_m: err,
        path_length_m: track.length_m,
        reentries: track.entries,
    };
    Ok((row, track.points))
}

impl Trace {
    /// Appends a line if the activity or the leg changed since the last step, and once a
    /// second in a baseline's single activity.
    pub(crate) fn record(&mut self, lib: &Library, est: &Estimate, out: &agent::guidance::Output) {
        let what = match out.activity {
            Activity::Coast { trim_id } => format!("coast trim {trim_id}"),
            Activity::Maneuver { maneuver_id, .. } => {
                let (from, to) = lib
                    .maneuver_index(maneuver_id)
                    .map_or((0, 0), |p| (lib.maneuvers[p].from, lib.maneuvers[p].to));
                format!("maneuver {maneuver_id} ({from} -> {to})")
            }
            Activity::Holding { .. } => "holding".into(),
            Activity::Pursuit => "pursuit".into(),
            Activity::Wpnav => format!("wpnav {:.0}", est.t_s.floor()),
            Activity::Capture => "capture (autopilot position)".into(),
            Activity::Stop => "stop (autopilot position)".into(),
            Activity::Nudge => "nudge into the radius".into(),
            Activity::Done => "done".into(),
        };
        let what = format!("leg {}: {what}", out.leg);
        if what == self.last {
            return;
        }
        let _ = writeln!(
            self.text,
            "t {:6.2} s  n {:7.2} e {:7.2} hdg {:6.1} deg  u {:5.2} v {:5.2} r {:5.2}  d {:6.2} m  ttg {:6.2} s  {what}",
            est.t_s,
            est.north_m,
            est.east_m,
            est.heading_rad.to_degrees(),
            est.u_m_s,
            est.v_m_s,
            est.r_rad_s,
            out.distance_m,
            out.time_to_go_s
        );
        self.last = what;
    }
}

/// The plan (mean parameters) and its open-loop execution in the simulator.
pub fn planned_and_open_loop(
    case: &Case,
    lib: &Library,
    policy: &Policy,
    name: &str,
    scenario: &str,
) -> Result<OpenLoop> {
    let start_pose = Pose::new(0.0, 0.0, case.start_heading_rad);
    let pl = plan(
        policy,
        lib,
        start_pose,
        case.start_trim,
        case.goal,
        MAX_FLIGHT_S,
    );
    let mut path_len = 0.0;
    for w in pl.path.windows(2) {
        path_len += (w[1].1.north_m - w[0].1.north_m).hypot(w[1].1.east_m - w[0].1.east_m);
    }
    let planned = Row {
        scenario: scenario.into(),
        seed: case.seed,
        policy: name.into(),
        mode: "planned".into(),
        reached: pl.reached,
        arrival_time_s: pl.predicted_time_s,
        predicted_time_s: pl.table_time_s,
        final_error_m: miss_m(&case.goal, pl.final_pose.north_m, pl.final_pose.east_m),
        path_length_m: path_len,
        reentries: u32::from(pl.reached),
    };
    // Replay the command sequence without feedback.
    let mut lp = start(case, lib)?;
    let mut track = Track::default();
    for a in &pl.actions {
        let q = match a.action {
            Action::Coast { trim } => trim,
            Action::Maneuver { maneuver } => lib.to_of(maneuver),
        };
        let t = &lib.trims[q];
        let cmd = VelocityCommand {
            u_m_s: t.u_cmd,
            v_m_s: t.v_cmd,
            h_m: ALT_M,
            r_rad_s: t.r_cmd,
        };
        for _ in 0..(a.duration_s / DT_S).round() as usize {
            lp.step(&cmd);
            let p = lp.sim.state.pos();
            track.add(p[0], p[1], &case.goal);
        }
    }
    let p = lp.sim.state.pos();
    let err = miss_m(&case.goal, p[0], p[1]);
    let open = Row {
        scenario: scenario.into(),
        seed: case.seed,
        policy: name.into(),
        mode: "open_loop".into(),
        reached: err <= case.goal.radius_m,
        arrival_time_s: pl.predicted_time_s,
        predicted_time_s: pl.predicted_time_s,
        final_error_m: err,
        path_length_m: track.length_m,
        reentries: track.entries,
    };
    Ok(OpenLoop {
        planned,
        open,
        plan: pl,
        track: track.points,
    })
}

/// Mean, sample standard deviation and 95th percentile of the finite values.
pub(crate) fn stats(v: &[f64]) -> (f64, f64, f64) {
    let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
    let mut s = v.clone();
    s.sort_by(f64::total_cmp);
    let p95 = s[((s.len() - 1) as f64 * 0.95).round() as usize];
    (mean, sd, p95)
}

/// Run one scenario set (`paper`, `random`, `small-target` or `wind`) and write
/// `DIR/<scenario>.csv`, `.md` and the figures. The small-target set wants tables built
/// for [`SMALL_TARGET_RADIUS_M`].
pub fn run(
    scenario: &str,
    lib: &Library,
    nominal: &Policy,
    robust: &Policy,
    seeds: u64,
    out: &Path,
) -> Result<Vec<Row>> {
    let cases = cases(scenario, lib, seeds).with_context(|| format!("no scenario {scenario:?}"))?;
    let about = match scenario {
        "paper" => format!("Start at the origin flying north at 3 m/s (trim 4), goal 5.1 m north and 24.9 m east, hover \
         within 0.5 m, heading free. Each seed draws a wind of 0-1 m/s from a random direction, 0.3 m/s \
         turbulence and a 5 % parameter spread; sensors RTK-grade. `ma-agent eval --scenario paper --seeds {seeds}`."),
        "random" => format!("{seeds} goals 3-40 m away in random directions, from random start trims and headings, hover within \
         0.5 m; the paper's disturbances. `ma-agent eval --scenario random --seeds {seeds}`."),
        "small-target" => format!("The paper's example (start 3 m/s north, goal 5.1 m north, 24.9 m east) and disturbances, with a \
         target radius of {SMALL_TARGET_RADIUS_M} m, the grid's distance step, and tables built for that radius \
         (D_max {SMALL_TARGET_DMAX_M} m). `ma-agent eval --scenario small-target --seeds {seeds}`."),
        _ => format!("The paper's example with a steady wind swept from 0 to 5 m/s over the {seeds} seeds (random \
         directions) and gusts of 0.2 x the wind speed. `ma-agent eval --scenario wind --seeds {seeds}`."),
    };
    run_scenario(scenario, &about, &cases, lib, nominal, robust, out)
}

fn run_scenario(
    scenario: &str,
    about: &str,
    cases: &[Case],
    lib: &Library,
    nominal: &Policy,
    robust: &Policy,
    out: &Path,
) -> Result<Vec<Row>> {
    let seeds = cases.len();
    let t0 = std::time::Instant::now();
    type Tracks = Vec<(String, Vec<(f64, f64)>)>;
    let results: Vec<(Vec<Row>, Tracks, Tracks)> = cases
        .par_iter()
        .map(|c| -> Result<(Vec<Row>, Tracks, Tracks)> {
            let (mut r, mut open_t, mut closed_t) = (Vec::new(), Vec::new(), Vec::new());
            for (name, p) in [("nominal", nominal), ("robust", robust)] {
                let ol = planned_and_open_loop(c, lib, p, name, scenario)?;
                r.push(ol.planned);
                r.push(ol.open);
                open_t.push((format!("{name}, open loop"), ol.track));
                let (row, ct) = closed_loop(c, lib, Some(p), name, scenario)?;
                r.push(row);
                closed_t.push((format!("{name}, closed loop"), ct));
            }
            let (row, ct) = closed_loop(c, lib, None, "pursuit", scenario)?;
            r.push(row);
            closed_t.push(("pursuit, closed loop".into(), ct));
            Ok((r, open_t, closed_t))
        })
        .collect::<Result<_>>()?;
    let figure_seeds = 5usize;
    let mut open_tracks: Tracks = Vec::new();
    let mut closed_tracks: Tracks = Vec::new();
    let mut rows: Vec<Vec<Row>> = Vec::new();
    for (i, (r, o, c)) in results.into_iter().enumerate() {
        if i < figure_seeds {
            open_tracks.extend(o);
            closed_tracks.extend(c);
        }
        rows.push(r);
    }
    let rows: Vec<Row> = rows.into_iter().flatten().collect();
    let wall = t0.elapsed().as_secs_f64();
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut csv = String::from("scenario,seed,policy,mode,reached,arrival_time_s,predicted_time_s,final_error_m,path_length_m,reentries\n");
    for r in &rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{:.3},{:.3},{:.3},{:.3},{}",
            r.scenario,
            r.seed,
            r.policy,
            r.mode,
            r.reached,
            r.arrival_time_s,
            r.predicted_time_s,
            r.final_error_m,
            r.path_length_m,
            r.reentries
        );
    }
    std::fs::write(out.join(format!("{scenario}.csv")), csv).context("writing the CSV")?;
    let mut md = String::new();
    let _ = writeln!(md, "# Scenario {scenario}, {seeds} seeds\n");
    let _ = writeln!(
        md,
        "{about} In-process flights, {wall:.1} s on {} threads.\n",
        rayon::current_num_threads()
    );
    let _ = writeln!(md, "| | paper | ours: mean | sd | p95 | reached |");
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    let pick = |policy: &str, mode: &str| -> Vec<&Row> {
        rows.iter()
            .filter(|r| r.policy == policy && r.mode == mode)
            .collect()
    };
    for (label, policy, mode, paper) in [
        ("planned time, nominal (s)", "nominal", "planned", "9.45"),
        ("planned time, robust (s)", "robust", "planned", "15.10"),
        ("flown time, nominal (s)", "nominal", "closed_loop", "20.63"),
        ("flown time, robust (s)", "robust", "closed_loop", "18.92"),
        ("flown time, pursuit (s)", "pursuit", "closed_loop", "-"),
    ] {
        let rs = pick(policy, mode);
        let (m, sd, p95) = stats(&rs.iter().map(|r| r.arrival_time_s).collect::<Vec<_>>());
        let reached = rs.iter().filter(|r| r.reached).count();
        // The paper's numbers are for its example only.
        let paper = if scenario == "paper" { paper } else { "-" };
        let _ = writeln!(
            md,
            "| {label} | {paper} | {m:.2} | {sd:.2} | {p95:.2} | {reached}/{} |",
            rs.len()
        );
    }
    let _ = writeln!(
        md,
        "\n| open-loop execution of the plan | miss distance: mean | sd | p95 | within 0.5 m |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    for policy in ["nominal", "robust"] {
        let rs = pick(policy, "open_loop");
        let (m, sd, p95) = stats(&rs.iter().map(|r| r.final_error_m).collect::<Vec<_>>());
        let inside = rs.iter().filter(|r| r.reached).count();
        let _ = writeln!(
            md,
            "| {policy} | {m:.2} m | {sd:.2} | {p95:.2} | {inside}/{} |",
            rs.len()
        );
    }
    let _ = writeln!(md, "\n| closed loop | abs(predicted - flown) mean (s) | abs(planned - flown) mean (s) | target entries mean | path length mean (m) |");
    let _ = writeln!(md, "|---|---|---|---|---|");
    for policy in ["nominal", "robust", "pursuit"] {
        let rs = pick(policy, "closed_loop");
        let (dm, _, _) = stats(
            &rs.iter()
                .map(|r| (r.predicted_time_s - r.arrival_time_s).abs())
                .collect::<Vec<_>>(),
        );
        // The open-loop plan's arrival (the paper's "planned time") against the flight.
        let plans = pick(policy, "planned");
        let planned = |r: &Row| {
            plans
                .iter()
                .find(|p| p.seed == r.seed)
                .map(|p| p.arrival_time_s)
        };
        let (pm, _, _) = stats(
            &rs.iter()
                .filter_map(|r| planned(r).map(|p| (p - r.arrival_time_s).abs()))
                .collect::<Vec<_>>(),
        );
        let (em, _, _) = stats(&rs.iter().map(|r| r.reentries as f64).collect::<Vec<_>>());
        let (lm, _, _) = stats(&rs.iter().map(|r| r.path_length_m).collect::<Vec<_>>());
        let pm = if plans.is_empty() {
            "-".to_owned()
        } else {
            format!("{pm:.2}")
        };
        let _ = writeln!(md, "| {policy} | {dm:.2} | {pm} | {em:.2} | {lm:.1} |");
    }
    md.push_str(&findings(scenario, &rows));
    let _ = writeln!(
        md,
        "\nThe pursuit baseline's \"predicted\" time is distance / speed plus the turn, not a table value. \
         \"predicted\": the table's time-to-go at the start (for the robust table, an expectation over its \
         perturbed primitives); \"planned\": the policy's open-loop plan (its roll-out with the nominal \
         primitives), the time the paper's Table compares with the flight.\n\n\
         Figures (first 5 seeds overlaid): `{scenario}-fig1-planned.svg` (the plans of the first seed), \
         `{scenario}-fig2-open-loop.svg` (plans executed without feedback), \
         `{scenario}-fig3-closed-loop.svg` (closed loop)."
    );
    std::fs::write(out.join(format!("{scenario}.md")), md).context("writing the report")?;
    write_figures(
        scenario,
        lib,
        nominal,
        robust,
        &cases[0],
        &open_tracks,
        &closed_tracks,
        out,
    )?;
    eprintln!(
        "ma-agent eval: {} rows in {wall:.1} s; wrote {}/{scenario}.csv and {scenario}.md",
        rows.len(),
        out.display()
    );
    Ok(rows)
}

#[allow(clippy::too_many_arguments)]
fn write_figures(
    scenario: &str,
    lib: &Library,
    nominal: &Policy,
    robust: &Policy,
    case: &Case,
    open_tracks: &[(String, Vec<(f64, f64)>)],
    closed_tracks: &[(String, Vec<(f64, f64)>)],
    out: &Path,
) -> Result<()> {
    use cost_tables::figures::{flight_svg, plans_svg, PlanFigure};
    let start = Pose::new(0.0, 0.0, case.start_heading_rad);
    let pn = plan(
        nominal,
        lib,
        start,
        case.start_trim,
        case.goal,
        MAX_FLIGHT_S,
    );
    let pr = plan(robust, lib, start, case.start_trim, case.goal, MAX_FLIGHT_S);
    let plans = [
        PlanFigure {
            label: "nominal plan",
            plan: &pn,
        },
        PlanFigure {
            label: "robust plan",
            plan: &pr,
        },
    ];
    let goal = (case.goal.north_m, case.goal.east_m);
    let goals = [(goal.0, goal.1, case.goal.radius_m)];
    let err = |e: Box<dyn std::error::Error>| anyhow::anyhow!("drawing a figure: {e}");
    plans_svg(
        &out.join(format!("{scenario}-fig1-planned.svg")),
        "Fig. 1: planned (mean parameters)",
        &plans,
        goal,
        case.goal.radius_m,
    )
    .map_err(err)?;
    fn tracks(t: &[(String, Vec<(f64, f64)>)]) -> Vec<(&str, Vec<(f64, f64)>)> {
        t.iter().map(|(l, p)| (l.as_str(), p.clone())).collect()
    }
    flight_svg(
        &out.join(format!("{scenario}-fig2-open-loop.svg")),
        "Fig. 2: the plans executed open loop (5 seeds)",
        &plans,
        &tracks(open_tracks),
        &goals,
    )
    .map_err(err)?;
    flight_svg(
        &out.join(format!("{scenario}-fig3-closed-loop.svg")),
        "Fig. 3: closed loop (5 seeds)",
        &[],
        &tracks(closed_tracks),
        &goals,
    )
    .map_err(err)?;
    Ok(())
}

/// `eval --trace SEED`: fly one case of a scenario with every policy and return the
/// decision trace and the rows, for replaying a failed run.
pub fn trace(
    scenario: &str,
    seed: u64,
    lib: &Library,
    nominal: &Policy,
    robust: &Policy,
) -> Result<String> {
    let all =
        cases(scenario, lib, seed.max(1)).with_context(|| format!("no scenario {scenario:?}"))?;
    let case = all[(seed.max(1) - 1) as usize];
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{scenario} seed {seed}: start trim {} heading {:.1} deg, goal n {:.2} e {:.2} radius {:.2} m, wind {:?} m/s",
        lib.trims[case.start_trim].id,
        case.start_heading_rad.to_degrees(),
        case.goal.north_m,
        case.goal.east_m,
        case.goal.radius_m,
        case.disturbances.wind_ned_m_s
    );
    for (name, p) in [
        ("nominal", Some(nominal)),
        ("robust", Some(robust)),
        ("pursuit", None),
    ] {
        let mut t = Trace::default();
        let (row, _) = closed_loop_traced(&case, lib, p, name, scenario, Some(&mut t))?;
        let t = t.text;
        let _ = writeln!(
            out,
            "\n## {name}: reached {} in {:.2} s (predicted {:.2} s), final error {:.2} m, path {:.1} m, entries {}\n{t}",
            row.reached, row.arrival_time_s, row.predicted_time_s, row.final_error_m, row.path_length_m, row.reentries
        );
    }
    Ok(out)
}
