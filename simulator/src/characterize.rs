//! Characterization of the primitive library in closed-loop simulation, as the paper did:
//! "steer to the start trim, step the command to the end trim, record dx, dy, dpsi at
//! completion and T_p as the time to reach steady state in the new trim; repeat over many
//! sequences and keep the mean and the maximal deviation" (paper-summary.md).
//!
//! Every run flies the full model with the velocity control system closed on the noisy,
//! lagged sensors, and draws its own disturbances from its seed:
//! - parameter spread (mass, inertias, hub stiffness, cyclic gains, lift slope) of +/-5 %;
//! - a steady wind of 0 to 1 m/s from a random direction, plus turbulence of 0.2 m/s;
//! - the initial state: the start trim with a body-velocity offset of up to +/-0.2 m/s on
//!   u and v, a random heading, then [`CampaignConfig::settle_s`] of flight in the start trim.
//!
//! Trims: the mean of u, v (heading frame) and the turn rate over 1-s blocks of a
//! [`CampaignConfig::window_s`] window after settling; maneuvers: T_p by the settling
//! rule, with the tolerances of xcell-model.md 2.2 (0.1 m/s, 0.02 rad/s); dx, dy are the
//! displacement in the heading frame at the step and dpsi the heading change, at the mean
//! T_p (each run's pose at its own T_p referred along the end trim,
//! [`automaton::steady::maneuver_row`]). The
//! rules (block means, the end trim's band, the centred 1-s average that must hold for
//! [`CampaignConfig::hold_s`], mean and signed maximal deviation over runs) are
//! [`automaton::steady`], shared with campaigns flown over a link; here they read the
//! true state at every 10 ms step.
//!
//! Deterministic for a seed: each run's seed is derived from (seed, primitive id, run), and
//! results are reduced in a fixed order whatever the thread count.

use crate::autopilot::{Gains, VelocityCommand};
use crate::disturbance::DisturbanceConfig;
use crate::model::{Model, State, DT_S};
use crate::sensors::{Estimate, SensorConfig};
use crate::sim::ClosedLoop;
use crate::trim::{trim, TrimSpec};
use automaton::catalog::Catalog;
use automaton::frame::wrap_pi;
use automaton::library::{Library, LibraryError, Meta};
use automaton::steady::{maneuver_row, trim_row, Band, BlockMeans, Rules, Settle};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// Campaign settings (defaults documented in the module doc).
#[derive(Clone, Debug)]
pub struct CampaignConfig {
    pub runs: usize,
    pub seed: u64,
    pub param_spread: f64,
    pub wind_max_m_s: f64,
    pub gust_sigma_m_s: f64,
    pub offset_m_s: f64,
    pub sensors: SensorConfig,
    /// Flight in the start trim before measuring or stepping.
    pub settle_s: f64,
    /// Trim measurement window.
    pub window_s: f64,
    /// How long a maneuver must stay inside the end trim's band to count as finished.
    pub hold_s: f64,
    /// Longest maneuver before a run is reported as not settling.
    pub max_maneuver_s: f64,
    pub tol_uv_m_s: f64,
    pub tol_r_rad_s: f64,
    pub altitude_m: f64,
    /// The velocity control system's gains on the characterized vehicle.
    pub gains: Gains,
    /// Which primitives to fly (default: the paper's catalogue).
    pub catalog: Catalog,
}

impl CampaignConfig {
    /// The steady-state rules of this campaign (shared with campaigns over a link).
    pub fn rules(&self) -> Rules {
        Rules {
            hold_s: self.hold_s,
            tol_uv_m_s: self.tol_uv_m_s,
            tol_r_rad_s: self.tol_r_rad_s,
        }
    }
}

impl Default for CampaignConfig {
    fn default() -> Self {
        Self {
            runs: 100,
            seed: 1,
            param_spread: 0.05,
            wind_max_m_s: 1.0,
            gust_sigma_m_s: 0.2,
            offset_m_s: 0.2,
            sensors: SensorConfig::default(),
            settle_s: 8.0,
            window_s: 10.0,
            hold_s: 1.0,
            max_maneuver_s: 25.0,
            tol_uv_m_s: 0.1,
            tol_r_rad_s: 0.02,
            altitude_m: 30.0,
            gains: Gains::default(),
            catalog: Catalog::paper(),
        }
    }
}

/// Why a campaign failed.
#[derive(Debug, thiserror::Error)]
pub enum CharacterizeError {
    #[error("trim {id} ({what}): the model has no trim for its commands")]
    NoTrim {
        id: u32,
        what: String,
        source: crate::trim::TrimError,
    },
    #[error("maneuver {id} ({what}): {failed} of {runs} runs did not settle in trim {to} within {max_s} s")]
    NoSettle {
        id: u32,
        what: String,
        to: u32,
        failed: usize,
        runs: usize,
        max_s: f64,
    },
    #[error("the characterized library is not valid: {0}")]
    Library(#[from] LibraryError),
}

fn run_seed(seed: u64, kind: u64, id: u32, run: usize) -> u64 {
    // SplitMix64 finalizer over the tuple: independent streams per run.
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(kind << 40)
        .wrapping_add((id as u64) << 20)
        .wrapping_add(run as u64);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One simulated vehicle under the velocity control system, with its run's disturbances.
struct Flight {
    lp: ClosedLoop,
    /// Unwrapped true heading.
    heading: f64,
    last_yaw: f64,
}

impl Flight {
    fn new(cfg: &CampaignConfig, start: &State, seed: u64) -> Self {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let wind_speed = cfg.wind_max_m_s * rng.random::<f64>();
        let wind_from = std::f64::consts::TAU * rng.random::<f64>();
        let dist = DisturbanceConfig {
            wind_ned_m_s: [
                -wind_speed * wind_from.cos(),
                -wind_speed * wind_from.sin(),
                0.0,
            ],
            gust_sigma_m_s: cfg.gust_sigma_m_s,
            param_spread: cfg.param_spread,
        };
        let mut s = *start;
        let heading = wrap_pi(std::f64::consts::TAU * rng.random::<f64>());
        let (roll, pitch, _) = s.euler();
        let vb = s.vel_body();
        s.set_attitude(roll, pitch, heading);
        let off = |rng: &mut Pcg64Mcg| cfg.offset_m_s * (2.0 * rng.random::<f64>() - 1.0);
        s.set_vel_body(vb + nalgebra::Vector3::new(off(&mut rng), off(&mut rng), 0.0));
        s.set_pos([0.0, 0.0, -cfg.altitude_m]);
        let lp =
            ClosedLoop::xcell_in_flight(s, &dist, cfg.param_spread, cfg.sensors, cfg.gains, seed);
        Self {
            lp,
            heading,
            last_yaw: heading,
        }
    }

    fn step(&mut self, cmd: &VelocityCommand) {
        self.lp.step(cmd);
        let (_, _, yaw) = self.lp.sim.state.euler();
        self.heading += wrap_pi(yaw - self.last_yaw);
        self.last_yaw = yaw;
    }

    /// True (u, v) in the heading frame and the turn rate.
    fn truth(&self) -> [f64; 3] {
        let (u, v) = Estimate::of(&self.lp.sim.state).vel_heading();
        [u, v, self.lp.sim.state.heading_rate()]
    }
}

fn command(u: f64, v: f64, r: f64, cfg: &CampaignConfig) -> VelocityCommand {
    VelocityCommand {
        u_m_s: u,
        v_m_s: v,
        h_m: cfg.altitude_m,
        r_rad_s: r,
    }
}

/// 1-s block means of (u, v, r) over the trim window of one run.
fn trim_run(
    cfg: &CampaignConfig,
    start: &State,
    cmd: &VelocityCommand,
    seed: u64,
) -> Vec<[f64; 3]> {
    let mut f = Flight::new(cfg, start, seed);
    for _ in 0..(cfg.settle_s / DT_S).round() as usize {
        f.step(cmd);
    }
    let mut means = BlockMeans::new(DT_S);
    let steps = (cfg.window_s).round() as usize * (1.0 / DT_S).round() as usize;
    for _ in 0..steps {
        f.step(cmd);
        means.push(f.truth());
    }
    means.blocks().to_vec()
}

/// One maneuver execution ([`automaton::steady::Settle`] on the true state at every step):
/// the settling step and the pose (dx, dy, dpsi in the heading frame at the step) after
/// every step flown, up to the settling decision; None if it did not settle.
fn maneuver_trace(
    cfg: &CampaignConfig,
    start: &State,
    from: &VelocityCommand,
    to: &VelocityCommand,
    band: Band,
    seed: u64,
) -> Option<(usize, Vec<[f64; 3]>)> {
    let mut f = Flight::new(cfg, start, seed);
    for _ in 0..(cfg.settle_s / DT_S).round() as usize {
        f.step(from);
    }
    let p0 = f.lp.sim.state.pos();
    let psi0 = f.heading;
    let (s0, c0) = psi0.sin_cos();
    let n_max = (cfg.max_maneuver_s / DT_S).round() as usize;
    let rules = cfg.rules();
    let mut settle = Settle::new(band, DT_S, &rules, n_max + 200);
    let steps = n_max + settle.lookahead();
    let mut poses: Vec<[f64; 3]> = Vec::with_capacity(steps);
    for _ in 0..steps {
        f.step(to);
        let p = f.lp.sim.state.pos() - p0;
        poses.push([
            c0 * p[0] + s0 * p[1],
            -s0 * p[0] + c0 * p[1],
            f.heading - psi0,
        ]);
        if let Some(e) = settle.push(f.truth()) {
            return Some((e, poses));
        }
        if settle.gave_up(n_max) {
            break;
        }
    }
    None
}

/// Progress callback: (done, total) jobs.
pub type Progress<'a> = &'a (dyn Fn(u64, u64) + Sync);

/// Run the campaign and build the library.
pub fn characterize(
    cfg: &CampaignConfig,
    progress: Progress,
) -> Result<Library, CharacterizeError> {
    let nominal = Model::default();
    let catalog = &cfg.catalog;
    let total = ((catalog.trims.len() + catalog.maneuvers.len()) * cfg.runs) as u64;
    let done = std::sync::atomic::AtomicU64::new(0);
    let tick = || {
        let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(d, total);
    };

    // Start states: the nominal model's trims.
    let mut starts = BTreeMap::new();
    for ct in &catalog.trims {
        let (id, what, u, v, r) = (ct.id, &ct.description, ct.u_cmd, ct.v_cmd, ct.r_cmd);
        let t = trim(
            &nominal,
            TrimSpec {
                u_m_s: u,
                v_m_s: v,
                r_rad_s: r,
            },
        )
        .map_err(|source| CharacterizeError::NoTrim {
            id,
            what: what.to_owned(),
            source,
        })?;
        starts.insert(id, t.state);
    }

    // Trims.
    let jobs: Vec<(usize, usize)> = (0..catalog.trims.len())
        .flat_map(|i| (0..cfg.runs).map(move |r| (i, r)))
        .collect();
    let blocks: Vec<Vec<[f64; 3]>> = jobs
        .par_iter()
        .map(|&(i, run)| {
            let t = &catalog.trims[i];
            let (id, u, v, r) = (t.id, t.u_cmd, t.v_cmd, t.r_cmd);
            let out = trim_run(
                cfg,
                &starts[&id],
                &command(u, v, r, cfg),
                run_seed(cfg.seed, 1, id, run),
            );
            tick();
            out
        })
        .collect();
    let mut trims = Vec::with_capacity(catalog.trims.len());
    for (i, ct) in catalog.trims.iter().enumerate() {
        let rows: Vec<[f64; 3]> = blocks[i * cfg.runs..(i + 1) * cfg.runs]
            .iter()
            .flatten()
            .copied()
            .collect();
        trims.push(trim_row(ct, &rows));
    }
    let trim_of = |id: u32| {
        trims
            .iter()
            .find(|t| t.id == id)
            .expect("catalogue names listed trims")
    };

    // Maneuvers.
    let jobs: Vec<(usize, usize)> = (0..catalog.maneuvers.len())
        .flat_map(|i| (0..cfg.runs).map(move |r| (i, r)))
        .collect();
    let results: Vec<Option<[f64; 4]>> = jobs
        .par_iter()
        .map(|&(i, run)| {
            let cm = &catalog.maneuvers[i];
            let (id, from, to) = (cm.id, cm.from, cm.to);
            let (a, b) = (trim_of(from), trim_of(to));
            let band = Band::of(b, &cfg.rules());
            let out = maneuver_trace(
                cfg,
                &starts[&from],
                &command(a.u_cmd, a.v_cmd, a.r_cmd, cfg),
                &command(b.u_cmd, b.v_cmd, b.r_cmd, cfg),
                band,
                run_seed(cfg.seed, 2, id, run),
            )
            .map(|(e, poses)| {
                let p = poses[e];
                [(e + 1) as f64 * DT_S, p[0], p[1], p[2]]
            });
            tick();
            out
        })
        .collect();
    let mut maneuvers = Vec::with_capacity(catalog.maneuvers.len());
    for (i, cm) in catalog.maneuvers.iter().enumerate() {
        let (id, what, to) = (cm.id, &cm.description, cm.to);
        let runs = &results[i * cfg.runs..(i + 1) * cfg.runs];
        let ok: Vec<[f64; 4]> = runs.iter().flatten().copied().collect();
        if ok.len() < runs.len() {
            return Err(CharacterizeError::NoSettle {
                id,
                what: what.to_owned(),
                to,
                failed: runs.len() - ok.len(),
                runs: runs.len(),
                max_s: cfg.max_maneuver_s,
            });
        }
        maneuvers.push(maneuver_row(cm, &ok, trim_of(to), DT_S));
    }

    let mut extra = BTreeMap::new();
    let s = |x: String| toml::Value::String(x);
    extra.insert(
        "generator".to_owned(),
        s(format!(
            "xcell-sim characterize --runs {} --seed {}{}",
            cfg.runs,
            cfg.seed,
            if catalog.name == Catalog::paper().name {
                String::new()
            } else {
                format!(" --catalog {}", catalog.name.trim_start_matches("xcell-"))
            }
        )),
    );
    extra.insert(
        "disturbances".to_owned(),
        s(format!(
            "parameter spread +/-{:.0} %, wind 0-{} m/s, turbulence {} m/s, initial offset +/-{} m/s, sensors rtk",
            cfg.param_spread * 100.0,
            cfg.wind_max_m_s,
            cfg.gust_sigma_m_s,
            cfg.offset_m_s
        )),
    );
    extra.insert(
        "method".to_owned(),
        s("see simulator/src/characterize.rs: trims from 1-s block means, maneuvers from command steps until settled in the end trim's band for 1 s, displacements at the mean settling time".to_owned()),
    );
    extra.insert(
        "identity".to_owned(),
        crate::vehicle::Vehicle::new(crate::vehicle::VehicleConfig::default()).identity_toml(),
    );
    let meta = Meta {
        command_frame: Default::default(),
        accel_feedforward: false,
        command_shaping: None,
        name: catalog.name.clone(),
        vehicle: "X-Cell 60 (Gavrilets model, velocity control system, characterized by xcell-sim)"
            .into(),
        complete: true,
        provisional: false,
        extra,
    };
    Ok(Library::from_parts(
        meta,
        trims,
        maneuvers,
        Path::new("<characterized>"),
    )?)
}

/// Every primitive of a characterized library, as markdown (for catalogues the paper has
/// no rows for).
pub fn summary_markdown(lib: &Library, cfg: &CampaignConfig) -> String {
    use std::fmt::Write;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Characterized library `{}`\n\nGenerated by `{}`; {} trims, {} maneuvers, {} runs each \
         ({}). Trims: means and maximal deviations of 1-s block means; maneuvers: time to settle \
         in the end trim's band for {} s, displacement and heading change at that time \
         (simulator/src/characterize.rs).\n",
        lib.meta.name,
        lib.meta
            .extra
            .get("generator")
            .and_then(|g| g.as_str())
            .unwrap_or("xcell-sim characterize"),
        lib.trims.len(),
        lib.maneuvers.len(),
        cfg.runs,
        lib.meta
            .extra
            .get("disturbances")
            .and_then(|g| g.as_str())
            .unwrap_or(""),
        cfg.hold_s
    );
    md.push_str(&lib.markdown_tables());
    md
}

/// The sample rows of the paper next to ours, as markdown; `notes` explains rows by id.
pub fn comparison_markdown(ours: &Library, paper: &Library, cfg: &CampaignConfig) -> String {
    use std::fmt::Write;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Characterized library against the paper's sample rows\n"
    );
    let _ = writeln!(
        md,
        "Generated by `xcell-sim characterize --runs {} --seed {}`; paper values from \
         `shared/reference/paper-samples.toml` (Tables 1 and 2 of Schouwenaars et al. 2003). \
         A row is flagged **large** when a mean differs by more than 0.2 m/s, 0.05 rad/s, \
         0.5 s, 1 m or 5 deg, or a deviation by more than a factor 3 (when the larger one \
         exceeds those limits). The notes after the tables explain each flagged row.\n",
        cfg.runs, cfg.seed
    );
    let _ = writeln!(md, "## Trims (u, v m/s; r rad/s; paper / ours)\n");
    let _ = writeln!(md, "| id | trim | u | v | r | eps_u | eps_v | eps_r | |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    let big = |a: f64, b: f64, lim: f64| (a - b).abs() > lim;
    let ratio = |a: f64, b: f64, lim: f64| {
        let (x, y) = (a.abs(), b.abs());
        x.max(y) > lim && (x.max(y) > 3.0 * x.min(y).max(1e-9))
    };
    for p in &paper.trims {
        let Some(o) = ours.trims.iter().find(|t| t.id == p.id) else {
            continue;
        };
        let flag = big(p.u, o.u, 0.2)
            || big(p.v, o.v, 0.2)
            || big(p.r, o.r, 0.05)
            || ratio(p.eps_u, o.eps_u, 0.2)
            || ratio(p.eps_v, o.eps_v, 0.2)
            || ratio(p.eps_r, o.eps_r, 0.05);
        let _ = writeln!(
            md,
            "| {} | {} | {:.2} / {:.2} | {:.2} / {:.2} | {:.2} / {:.3} | {:.2} / {:.3} | {:.2} / {:.3} | {:.2} / {:.3} | {} |",
            p.id, p.description, p.u, o.u, p.v, o.v, p.r, o.r, p.eps_u, o.eps_u, p.eps_v, o.eps_v, p.eps_r, o.eps_r,
            if flag { "**large**" } else { "" }
        );
    }
    let _ = writeln!(
        md,
        "\n## Maneuvers (T s; dx, dy m; dpsi deg; paper / ours)\n"
    );
    let _ = writeln!(
        md,
        "| id | maneuver | from-to | T | dx | dy | dpsi | eps_T | eps_dx | eps_dy | eps_dpsi | |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for p in &paper.maneuvers {
        let Some(o) = ours.maneuvers.iter().find(|m| m.id == p.id) else {
            continue;
        };
        let flag = big(p.duration, o.duration, 0.5)
            || big(p.dx, o.dx, 1.0)
            || big(p.dy, o.dy, 1.0)
            || big(p.dpsi_deg, o.dpsi_deg, 5.0)
            || ratio(p.eps_dx, o.eps_dx, 1.0)
            || ratio(p.eps_dy, o.eps_dy, 1.0)
            || ratio(p.eps_dpsi_deg, o.eps_dpsi_deg, 5.0);
        let _ = writeln!(
            md,
            "| {} | {} | {}-{} | {:.2} / {:.2} | {:.2} / {:.2} | {:.2} / {:.2} | {:.1} / {:.1} | {:.2} / {:.2} | {:.2} / {:.2} | {:.2} / {:.2} | {:.1} / {:.1} | {} |",
            p.id, p.description, p.from, p.to, p.duration, o.duration, p.dx, o.dx, p.dy, o.dy, p.dpsi_deg, o.dpsi_deg,
            p.eps_duration, o.eps_duration, p.eps_dx, o.eps_dx, p.eps_dy, o.eps_dy, p.eps_dpsi_deg, o.eps_dpsi_deg,
            if flag { "**large**" } else { "" }
        );
    }
    md.push_str(NOTES);
    md
}

/// Why the characterized rows differ from the paper's (written from the comparison).
const NOTES: &str = include_str!("characterize_notes.md");

#[cfg(test)]
mod tests {
    use super::*;
    use automaton::steady::refer_to;

    /// The rows refer each run's pose at its own T_p to the mean T_p along the end trim
    /// (`automaton::steady::maneuver_row`). Checked against the flown pose at the mean
    /// T_p, for the maneuvers whose settling times spread most (an acceleration to 10 m/s
    /// and a sharp turn entry at 3 m/s): the referred pose is within a few per cent of the
    /// spread it removes.
    #[test]
    fn referred_poses_are_where_the_runs_were_at_the_mean_duration() {
        let cfg = CampaignConfig {
            catalog: Catalog::envelope(),
            ..CampaignConfig::default()
        };
        let lib = Library::parse(
            include_str!("../../cost-tables/library/xcell-envelope.toml"),
            Path::new("xcell-envelope.toml"),
        )
        .unwrap();
        let nominal = Model::default();
        let start_of = |id: u32| {
            let t = lib.trims.iter().find(|t| t.id == id).unwrap();
            let spec = TrimSpec {
                u_m_s: t.u_cmd,
                v_m_s: t.v_cmd,
                r_rad_s: t.r_cmd,
            };
            (t, trim(&nominal, spec).unwrap().state)
        };
        for what in [
            "forward at 7 m/s to forward at 10 m/s",
            "forward at 3 m/s to right turn at 3 m/s, 1.2 rad/s",
        ] {
            let m = lib
                .maneuvers
                .iter()
                .find(|m| m.description == what)
                .unwrap();
            let ((a, start), (b, _)) = (start_of(m.from), start_of(m.to));
            let runs: Vec<(usize, Vec<[f64; 3]>)> = (0..30)
                .filter_map(|run| {
                    maneuver_trace(
                        &cfg,
                        &start,
                        &command(a.u_cmd, a.v_cmd, a.r_cmd, &cfg),
                        &command(b.u_cmd, b.v_cmd, b.r_cmd, &cfg),
                        Band::of(b, &cfg.rules()),
                        run_seed(cfg.seed, 2, m.id, run),
                    )
                })
                .collect();
            assert_eq!(runs.len(), 30, "{what}: every run settles");
            let t_mean = runs.iter().map(|(e, _)| (e + 1) as f64 * DT_S).sum::<f64>() / 30.0;
            let k_mean = (t_mean / DT_S).round() as usize - 1;
            let (mut raw_spread, mut worst_error) = (0.0f64, 0.0f64);
            for (e, poses) in &runs {
                let Some(flown) = poses.get(k_mean) else {
                    continue;
                };
                let at_settle = [
                    (e + 1) as f64 * DT_S,
                    poses[*e][0],
                    poses[*e][1],
                    poses[*e][2],
                ];
                let referred = refer_to(at_settle, (k_mean + 1) as f64 * DT_S, b);
                let error = (referred[1] - flown[0]).hypot(referred[2] - flown[1]);
                worst_error = worst_error.max(error);
                raw_spread =
                    raw_spread.max((at_settle[1] - flown[0]).hypot(at_settle[2] - flown[1]));
            }
            assert!(
                raw_spread > 1.0,
                "{what}: the settling times spread ({raw_spread:.2} m)"
            );
            assert!(
                worst_error < 0.1 * raw_spread && worst_error < 0.5,
                "{what}: referred pose off the flown one by {worst_error:.3} m (raw {raw_spread:.2} m)"
            );
        }
    }
}
