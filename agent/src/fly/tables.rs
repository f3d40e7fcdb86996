//! The library for the vehicle met and its tables: the hover table, the DO_CHANGE_SPEED
//! libraries' and the pass-through family members, built in the background while the
//! vehicle boots.

use super::mission_legs::{MissionLegs, SpeedLimits};
use super::speed::{SpeedClass, SpeedClasses};
use super::{FlyOptions, FlyPolicy};
use crate::guidance::Leg;
use crate::link::Link;
use crate::pass_tables::{Family, PassTables, PASS_CIRCLE_OF_RADIUS};
use anyhow::{Context, Result};
use automaton::{Library, Policy, SolverSettings};
use std::time::Duration;

/// The library `opts` fly: `--library` (the envelope library without it), below
/// `--max-speed`.
pub(super) fn flight_library(opts: &FlyOptions) -> Result<Library> {
    let lib = cost_tables::defaults::load_library(
        opts.library.as_ref(),
        cost_tables::defaults::Builtin::Envelope,
    )?;
    Ok(match opts.max_speed_m_s {
        Some(v) => lib
            .with_max_speed(v)
            .with_context(|| format!("--max-speed {v}"))?,
        None => lib,
    })
}

/// The hover goal's share of a waypoint's acceptance radius (a margin for the flown path).
pub const HOVER_GOAL_OF_RADIUS: f64 = 0.8;

/// The hover table's goal radius for a mission whose smallest acceptance radius is
/// `smallest_m`: its share of it ([`HOVER_GOAL_OF_RADIUS`], a margin for the flown path),
/// rounded down to 0.1 m (a few tables serve many missions), but not
/// below the smaller of that radius and 0.5 m (the paper's goal radius, and what a
/// mission of 0.5 m radii has always been flown to). A hover goal much tighter than the
/// mission's radius costs time for nothing: on ArduPilot's SITL a 0.5 m goal for 1 m
/// radii made the last approach a 3 to 1 m/s step with course steps of 45-90 deg, 4 s
/// within 3 m of the waypoint (docs/results.md, 2026-12-23).
pub(super) fn goal_radius_m(smallest_m: f64) -> f64 {
    let share = (HOVER_GOAL_OF_RADIUS * smallest_m * 10.0 + 1e-9).floor() / 10.0;
    share.max(smallest_m.min(0.5)).min(smallest_m)
}

/// `opts` with the hover table's goal radius for `legs` (`--goal-radius` if given, else
/// [`goal_radius_m`] of their smallest acceptance radius; without legs, of `--radius`).
pub(super) fn with_goal_radius(opts: &FlyOptions, legs: Option<&MissionLegs>) -> FlyOptions {
    let smallest = legs
        .and_then(|ml| ml.legs.iter().map(|l| l.radius_m).reduce(f64::min))
        .unwrap_or(opts.radius_m);
    FlyOptions {
        goal_radius_m: Some(
            opts.goal_radius_m
                .unwrap_or_else(|| goal_radius_m(smallest)),
        ),
        ..opts.clone()
    }
}

/// The hover table's policy of `lib` (the [`flight_library`] of `opts`: loaded, or built
/// on first use and cached); `building` is called once a build has passed its first sweep
/// (every input checked).
fn load_policy(
    opts: &FlyOptions,
    lib: &Library,
    building: &mut dyn FnMut(),
) -> Result<Option<Policy>> {
    let Some(spec) = opts.policy.table() else {
        return Ok(None); // a baseline: no table
    };
    let table = match &opts.table {
        Some(p) => automaton::CostTable::load_for(p, lib)?,
        None => {
            let goal_m = opts.goal_radius_m.unwrap_or(opts.radius_m.min(0.5));
            hover_table(lib, spec, opts.policy, goal_m, building)?
        }
    };
    Ok(Some(Policy::new(table, lib, 1.0 / opts.rate_hz)?))
}

/// The hover table of `lib` for `spec` (`policy`, its name in the messages) with a goal
/// of `goal_m`, from the table cache or built on first use and cached; `building` is
/// called once a build has passed its first sweep.
fn hover_table(
    lib: &Library,
    spec: automaton::PolicySpec,
    policy: FlyPolicy,
    goal_m: f64,
    building: &mut dyn FnMut(),
) -> Result<automaton::CostTable> {
    let grid = cost_tables::defaults::default_grid(lib, goal_m);
    let settings = SolverSettings::default();
    let (t, path, built) = cost_tables::cache::load_or_build(lib, grid, spec, settings, || {
        eprintln!("ma-agent: building the {policy} table (first use; cached afterwards)...");
        let (t, s) = cost_tables::bellman::solve(lib, grid, spec, settings, &mut |sweep, _| {
            if sweep == 1 {
                building();
            }
        })?;
        eprintln!("ma-agent: built in {:.1} s", s.wall_s);
        Ok(t)
    })?;
    if built {
        eprintln!("ma-agent: cached {}", path.display());
    }
    Ok(t)
}

/// `ma-agent cache fill`: every table `fly` would use with `lib` and `policy` for
/// missions of acceptance radius `radius_m` (and a hover goal of `goal_m`, default
/// [`goal_radius_m`] of it), into the table cache ahead of the flights: the hover table
/// and the pass-through family's 48 members (`Family::fill`). `on_member(k, n, bin,
/// built)` after each member. The members' keys are those `fly` computes at `rate_hz`.
pub fn fill_cache(
    lib: &Library,
    policy: FlyPolicy,
    (radius_m, goal_m): (f64, Option<f64>),
    rate_hz: f64,
    on_member: &mut dyn FnMut(usize, usize, cost_tables::passthrough::FamilyBin, bool),
) -> Result<()> {
    let Some(spec) = policy.table() else {
        anyhow::bail!("--policy {policy} has no tables (a baseline)");
    };
    if !(radius_m > 0.0 && radius_m.is_finite()) {
        anyhow::bail!("--radius {radius_m}: must be a positive number of metres");
    }
    if let Some(g) = goal_m.filter(|g| !(*g > 0.0 && g.is_finite())) {
        anyhow::bail!("--goal-radius {g}: must be a positive number of metres");
    }
    let goal_m = goal_m.unwrap_or_else(|| goal_radius_m(radius_m));
    let table = hover_table(lib, spec, policy, goal_m, &mut || {})?;
    let base = Policy::new(table, lib, 1.0 / rate_hz)?;
    let circle_mm = (PASS_CIRCLE_OF_RADIUS * radius_m * 1e3).round() as u32;
    Family::fill(lib, &base, circle_mm, on_member)
}

/// The core of each speed limit a mission's DO_CHANGE_SPEED puts in force (`limits`):
/// the library without its faster trims and its own tables, as `--max-speed` makes them,
/// and the pass-through family members of the `legs` flown under it (all built on first
/// use, cached).
pub(super) fn speed_classes(
    opts: &FlyOptions,
    limits: &SpeedLimits,
    legs: &[Leg],
) -> Result<SpeedClasses> {
    limits
        .distinct
        .iter()
        .map(|(v, line)| {
            let mut o = opts.clone();
            o.max_speed_m_s = Some(opts.max_speed_m_s.map_or(*v, |m| m.min(*v)));
            let context = || format!("{line}: DO_CHANGE_SPEED to {v} m/s");
            let lib = flight_library(&o).with_context(context)?;
            let policy = load_policy(&o, &lib, &mut || {}).with_context(context)?;
            let family = match (&policy, o.pass_tables && o.pass_family) {
                (Some(p), true) => {
                    let under = |i: usize| limits.per_leg.get(i).copied().flatten() == Some(*v);
                    let keys = Family::keys_for_where(legs, &under);
                    Family::for_keys(&lib, p, &keys, &mut |k, n, bin| {
                        eprintln!(
                            "ma-agent: building pass-through family member {k} (next {:.0} m, turn {:.0} deg) of the {n} the legs at {v} m/s use (first use, cached)...",
                            bin.next_m(),
                            bin.turn_rad().to_degrees()
                        )
                    })
                    .with_context(context)?
                }
                _ => Family::default(),
            };
            Ok(SpeedClass {
                cap_m_s: *v,
                lib,
                policy,
                pass: PassTables::Family(family),
            })
        })
        .collect()
}

/// Builds (or loads from the cache) the tables of `lib` (`o`'s [`flight_library`]) in the
/// background: the hover table, then the DO_CHANGE_SPEED libraries' and the pass-through
/// family members that the mission's legs from its own home (`prelim`) need. With `members_first` (the bundled
/// simulator, built before it starts) the handle returns once the members are built too;
/// otherwise it returns with the hover table and the members go on building on a thread of
/// their own, into the cache, while the vehicle boots (the flight's own request for them,
/// `spawn_pass_tables`, loads them or waits on the cache's lock for the one in progress).
/// The receiver hears once a hover table build is under way, past its first sweep (a
/// table loaded from the cache, or refused, is never heard of: the handle ends first).
pub(super) fn build_tables(
    o: FlyOptions,
    lib: Library,
    prelim: Option<MissionLegs>,
    members_first: bool,
) -> (TablesTask, tokio::sync::oneshot::Receiver<()>) {
    let (tx, building) = tokio::sync::oneshot::channel();
    let limits = prelim
        .as_ref()
        .map_or_else(SpeedLimits::default, |ml| ml.speed_limits(&lib));
    let prelim_legs = prelim.map(|ml| ml.legs);
    let task = tokio::task::spawn_blocking(move || {
        let mut tx = Some(tx);
        let policy = load_policy(&o, &lib, &mut || {
            if let Some(tx) = tx.take() {
                let _ = tx.send(());
            }
        })?;
        // The DO_CHANGE_SPEED libraries' tables, kept for the flight.
        let classes = match &prelim_legs {
            Some(legs) if !limits.distinct.is_empty() => Some((
                legs.clone(),
                limits.clone(),
                speed_classes(&o, &limits, legs)?,
            )),
            _ => None,
        };
        // Kept as they come: the flight takes them as they are, without loading them
        // again (for the bundled simulator, while it flies its start state).
        let members = SharedFamily::default();
        if let (Some(p), Some(legs), true) = (&policy, prelim_legs, o.pass_tables && o.pass_family)
        {
            let (p, into) = (p.clone(), members.clone());
            let build = move || {
                // Done however it ends (a panic too): the flight builds what is missing.
                let _done = FinishOnDrop(into.clone());
                Family::build_for_mission(&lib, &p, &legs, &|_| None, &mut |k, m| {
                    into.insert(k, m);
                    true
                })
            };
            if members_first {
                build()?;
            } else {
                // Errors show again when the flight asks for the members.
                std::thread::spawn(move || drop(build()));
            }
        } else {
            members.finish();
        }
        Ok::<_, anyhow::Error>(Tables {
            policy,
            members,
            classes,
        })
    });
    (task, building)
}

/// The tables built before the flight: the hover table's policy (None: a baseline flies)
/// and the pass-through members loaded so far (all of them for the bundled simulator,
/// built before it starts; else growing on their own thread while the vehicle readies).
pub(super) struct Tables {
    pub policy: Option<Policy>,
    pub members: SharedFamily,
    /// The DO_CHANGE_SPEED cores built for the legs and limits of the mission's own home:
    /// the flight takes them as they are if its legs are the same.
    pub classes: Option<(Vec<Leg>, SpeedLimits, SpeedClasses)>,
}

/// Pass-through members shared between the thread that builds them before the flight and
/// the flight's own builder ([`spawn_pass_tables`]), which takes each from it as it comes
/// instead of building it a second time beside it.
pub(super) type SharedFamily = std::sync::Arc<EarlyMembers>;

/// Marks the thread before the flight done when dropped.
struct FinishOnDrop(SharedFamily);

impl Drop for FinishOnDrop {
    fn drop(&mut self) {
        self.0.finish();
    }
}

/// The members the thread before the flight has built so far, and whether it is done.
#[derive(Default)]
pub(super) struct EarlyMembers {
    state: std::sync::Mutex<(Family, bool)>,
    changed: std::sync::Condvar,
}

impl EarlyMembers {
    fn lock(&self) -> std::sync::MutexGuard<'_, (Family, bool)> {
        // A builder that panicked left the members it had: they are still whole.
        self.state
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn insert(&self, key: crate::pass_tables::FamilyKey, member: std::sync::Arc<Policy>) {
        self.lock().0.insert(key, member);
        self.changed.notify_all();
    }

    /// The thread is done: nothing more will come.
    fn finish(&self) {
        self.lock().1 = true;
        self.changed.notify_all();
    }

    /// The member `key` once the thread has it, or None once it is done without it (a
    /// blocking wait: for the flight's builder thread).
    fn wait_for(&self, key: &crate::pass_tables::FamilyKey) -> Option<std::sync::Arc<Policy>> {
        let mut g = self.lock();
        loop {
            if let Some(m) = g.0.get(key) {
                return Some(m);
            }
            if g.1 {
                return None;
            }
            g = self
                .changed
                .wait(g)
                .unwrap_or_else(std::sync::PoisonError::into_inner);
        }
    }
}

/// The hover table's build.
pub(super) type TablesTask = tokio::task::JoinHandle<Result<Tables>>;

/// The options with the library to fly (see [`crate::identity`]): `--library` as given,
/// with a warning when it records another vehicle; else the built-in library whose
/// recorded vehicle is this one; else the envelope library, with a warning saying how to
/// characterize this vehicle.
pub(super) async fn choose_library(link: &Link, opts: &FlyOptions, url: &str) -> FlyOptions {
    let seen = crate::identity::read(link, Duration::from_secs(3)).await;
    let mut o = opts.clone();
    let how = format!(
        "characterize this one: ma-agent characterize --connect {url} --catalog envelope --out my-heli.toml, then --library my-heli.toml"
    );
    match &opts.library {
        Some(given) => {
            let recorded = given
                .load()
                .ok()
                .and_then(|l| crate::identity::Identity::of_library(&l));
            match recorded.map(|r| r.differences(&seen)) {
                Some(d) if d.is_empty() => {}
                Some(d) => eprintln!(
                    "ma-agent: warning: library {given} was characterized on another vehicle ({}); {how}",
                    d.join(", ")
                ),
                None => eprintln!(
                    "ma-agent: library {given} records no vehicle identity: it cannot be checked against this one"
                ),
            }
        }
        None => match crate::identity::matching_builtin(&seen) {
            Some(b) => {
                if b != cost_tables::defaults::Builtin::Envelope {
                    eprintln!("ma-agent: flying the built-in library `{}`, characterized on this vehicle", b.name());
                }
                o.library = Some(cost_tables::defaults::LibraryArg::Builtin(b));
            }
            None => eprintln!(
                "ma-agent: warning: no built-in library was characterized on this vehicle ({} {}, firmware {}): flying the bundled simulator's envelope library, whose predictions will be off; {how}",
                seen.autopilot, seen.mav_type, seen.firmware
            ),
        },
    }
    o
}

/// Pass-through tables as they come from the builder's thread: family members one by one
/// (in the order the flight needs them), or a mission's own tables all at once; the
/// channel closes when every one is there.
pub(super) enum PassUpdate {
    Member(
        crate::pass_tables::FamilyKey,
        std::sync::Arc<automaton::Policy>,
    ),
    Exact(Vec<Option<automaton::Policy>>),
}

/// Pass-through tables still building: they arrive on this channel.
pub(super) type PassLater = tokio::sync::mpsc::UnboundedReceiver<Result<PassUpdate>>;

/// Builds (or loads from the cache) the pass-through tables of `legs` on a thread of its
/// own: the precomputed family's members in the order the flight needs them, each sent as
/// soon as it is ready (one the thread before the flight, `have`, builds or has built is
/// waited for and taken from it, as it is; only those it does not build are built here),
/// or with `family` false the mission's own.
pub(super) fn spawn_pass_tables(
    lib: automaton::Library,
    base: automaton::Policy,
    legs: Vec<Leg>,
    (family, have): (bool, SharedFamily),
) -> PassLater {
    let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
    std::thread::spawn(move || {
        let held = |k: &crate::pass_tables::FamilyKey| have.wait_for(k);
        let done = if family {
            Family::build_for_mission(&lib, &base, &legs, &held, &mut |k, p| {
                tx.send(Ok(PassUpdate::Member(k, p))).is_ok()
            })
        } else {
            crate::pass_tables::build(&lib, &base, &legs, true)
                .map(|t| drop(tx.send(Ok(PassUpdate::Exact(t)))))
        };
        if let Err(e) = done {
            let _ = tx.send(Err(e));
        }
    });
    rx
}

/// Pass-through tables still building when the flight ended finish for the next flight
/// (Ctrl-C skips).
pub(super) async fn finish_building(
    pass_later: Option<PassLater>,
    stop: &mut tokio::sync::watch::Receiver<bool>,
) {
    if let Some(mut rx) = pass_later {
        eprintln!(
            "ma-agent: finishing the pass-through tables for the next flight (Ctrl-C skips)..."
        );
        tokio::select! {
            _ = async { while rx.recv().await.is_some() {} } => {}
            _ = stop.wait_for(|&s| s) => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::goal_radius_m;

    #[test]
    fn the_hover_goal_is_most_of_the_smallest_radius_and_never_outside_it() {
        // 1 m radii: 0.8 m (not the paper's 0.5 m); 0.5 m radii: 0.5 m, as always.
        assert_eq!(goal_radius_m(1.0), 0.8);
        assert_eq!(goal_radius_m(0.5), 0.5);
        assert_eq!(goal_radius_m(2.0), 1.6);
        assert_eq!(goal_radius_m(0.3), 0.3);
        assert_eq!(goal_radius_m(0.7), 0.5);
        for r in [0.05, 0.2, 0.5, 0.64, 0.9, 1.25, 3.0, 10.0] {
            let g = goal_radius_m(r);
            assert!(g > 0.0 && g <= r, "{r} m radius: goal {g} m");
        }
    }
}
