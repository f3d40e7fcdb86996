//! The flight's set-up: the mission as legs, the library for the vehicle met and its
//! tables (built in the background while the vehicle boots).

use super::FlyOptions;
use crate::guidance::Leg;
use crate::link::Link;
use anyhow::{bail, Context, Result};
use automaton::{Library, Policy, PolicySpec, SolverSettings};
use missions::{Command, Mission, Position};
use std::path::PathBuf;
use std::time::Duration;

/// The mission as legs in metres from home, plus what to do at the end.
/// A mission as legs: the take-off altitude (if it has a take-off), whether it ends
/// landing, and the mission item each leg comes from.
pub(super) struct MissionLegs {
    pub(super) legs: Vec<Leg>,
    pub(super) takeoff_alt: Option<f64>,
    pub(super) land_at_end: bool,
    pub(super) items: Vec<usize>,
}

pub(super) fn legs_of(
    mission: &Mission,
    home: (f64, f64, f64),
    opts: &FlyOptions,
) -> Result<MissionLegs> {
    let mut legs = Vec::new();
    // The mission item each leg comes from (for the vehicle's MISSION_CURRENT).
    let mut items = Vec::new();
    let mut takeoff_alt = None;
    let mut land_at_end = false;
    let file = mission.file.display();
    for (index, it) in mission.items.iter().enumerate() {
        let (n, e, alt) = match it.position {
            Position::Global {
                lat_deg,
                lon_deg,
                alt_m,
                amsl,
            } => {
                let (n, e) = automaton::frame::ned_from_geo((home.0, home.1), lat_deg, lon_deg);
                (Some(n), Some(e), if amsl { alt_m - home.2 } else { alt_m })
            }
            Position::Local {
                north_m,
                east_m,
                alt_m,
            } => (Some(north_m), Some(east_m), alt_m),
            Position::None { alt_m } => (None, None, alt_m),
        };
        if let (Some(n), Some(e)) = (n, e) {
            if n.hypot(e) > opts.max_range_m {
                bail!(
                    "{file}: {}: the waypoint is {:.0} m from home, beyond --max-range {:.0} m",
                    it.origin,
                    n.hypot(e),
                    opts.max_range_m
                );
            }
        }
        match it.command {
            Command::Takeoff => takeoff_alt = Some(alt),
            Command::Waypoint { hold_s, radius_m } => {
                items.push(index);
                legs.push(Leg {
                    north_m: n.expect("waypoints have positions"),
                    east_m: e.expect("waypoints have positions"),
                    alt_m: alt,
                    radius_m: radius_m.unwrap_or(opts.radius_m).max(opts.radius_m),
                    hold_s,
                    pass_through: !opts.stop_at_waypoints,
                });
            }
            Command::LoiterTime { time_s } => {
                items.push(index);
                legs.push(Leg {
                    north_m: n.expect("loiters have positions"),
                    east_m: e.expect("loiters have positions"),
                    alt_m: alt,
                    radius_m: opts.radius_m,
                    hold_s: time_s,
                    pass_through: false,
                });
            }
            Command::Land => {
                if let (Some(n), Some(e)) = (n, e) {
                    let alt = legs.last().map_or(10.0, |l: &Leg| l.alt_m);
                    items.push(index);
                    legs.push(Leg {
                        north_m: n,
                        east_m: e,
                        alt_m: alt,
                        radius_m: opts.radius_m,
                        hold_s: 0.0,
                        pass_through: false,
                    });
                }
                land_at_end = true;
                break;
            }
            Command::ReturnToLaunch => {
                let alt = legs.last().map_or(10.0, |l: &Leg| l.alt_m);
                items.push(index);
                legs.push(Leg {
                    north_m: 0.0,
                    east_m: 0.0,
                    alt_m: alt,
                    radius_m: opts.radius_m,
                    hold_s: 0.0,
                    pass_through: false,
                });
                land_at_end = true;
                break;
            }
        }
    }
    if legs.is_empty() {
        bail!("{file}: no waypoint to fly");
    }
    Ok(MissionLegs {
        legs,
        takeoff_alt,
        land_at_end,
        items,
    })
}

fn load_policy(opts: &FlyOptions) -> Result<(Library, Option<Policy>)> {
    let lib = cost_tables::defaults::load_library(
        opts.library.as_deref(),
        cost_tables::defaults::Builtin::Envelope,
    )?;
    let lib = match opts.max_speed_m_s {
        Some(v) => lib
            .with_max_speed(v)
            .with_context(|| format!("--max-speed {v}"))?,
        None => lib,
    };
    let spec = match opts.policy.as_str() {
        "robust" => PolicySpec::robust(),
        "nominal" => PolicySpec::nominal(),
        "pursuit" | "wpnav" => return Ok((lib, None)),
        other => bail!("--policy {other:?}: expected robust, nominal, wpnav or pursuit"),
    };
    let table = match &opts.table {
        Some(p) => automaton::CostTable::load_for(p, &lib)?,
        None => {
            let grid = cost_tables::defaults::default_grid(&lib, opts.radius_m.min(0.5));
            let settings = SolverSettings::default();
            let (t, path, built) =
                cost_tables::cache::load_or_build(&lib, grid, spec, settings, || {
                    eprintln!(
                        "ma-agent: building the {} table (first use; cached afterwards)...",
                        opts.policy
                    );
                    let (t, s) =
                        cost_tables::bellman::solve(&lib, grid, spec, settings, &mut |_, _| {})?;
                    eprintln!("ma-agent: built in {:.1} s", s.wall_s);
                    Ok(t)
                })?;
            if built {
                eprintln!("ma-agent: cached {}", path.display());
            }
            t
        }
    };
    let policy = Policy::new(table, &lib, 0.05)?;
    Ok((lib, Some(policy)))
}

/// Builds (or loads from the cache) the tables of `o`'s library in the background: the
/// hover table, then, for a file mission, the pass-through family members it needs, from
/// the mission's own home (or first waypoint). With `members_first` (the bundled
/// simulator, built before it starts) the handle returns once the members are built too;
/// otherwise it returns with the hover table and the members go on building on a thread of
/// their own, into the cache, while the vehicle boots (the flight's own request for them,
/// `spawn_pass_tables`, loads them or waits on the cache's lock for the one in progress).
/// The legs from the vehicle's home are the same up to the first approach.
pub(super) fn build_tables(
    o: FlyOptions,
    file_mission: Option<&Mission>,
    members_first: bool,
) -> tokio::task::JoinHandle<Result<(Library, Option<Policy>)>> {
    let prelim_legs = file_mission.and_then(|m| {
        let home = m
            .home
            .map(|h| (h.lat_deg, h.lon_deg, h.alt_amsl_m))
            .or_else(|| {
                m.items.iter().find_map(|it| match it.position {
                    Position::Global {
                        lat_deg, lon_deg, ..
                    } => Some((lat_deg, lon_deg, 0.0)),
                    _ => None,
                })
            })?;
        legs_of(m, home, &o).ok().map(|ml| ml.legs)
    });
    tokio::task::spawn_blocking(move || {
        let (lib, policy) = load_policy(&o)?;
        if let (Some(p), Some(legs), true) = (&policy, prelim_legs, o.pass_tables && o.pass_family)
        {
            let (lib, p) = (lib.clone(), p.clone());
            let members =
                move || crate::pass_tables::Family::for_mission_reporting(&lib, &p, &legs);
            if members_first {
                members()?;
            } else {
                // Errors show again when the flight asks for the members.
                std::thread::spawn(move || drop(members()));
            }
        }
        Ok::<_, anyhow::Error>((lib, policy))
    })
}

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
            let recorded = cost_tables::defaults::load_library(Some(given), cost_tables::defaults::Builtin::Envelope)
                .ok()
                .and_then(|l| crate::identity::Identity::of_library(&l));
            match recorded.map(|r| r.differences(&seen)) {
                Some(d) if d.is_empty() => {}
                Some(d) => eprintln!(
                    "ma-agent: warning: library {} was characterized on another vehicle ({}); {how}",
                    given.display(),
                    d.join(", ")
                ),
                None => eprintln!(
                    "ma-agent: library {} records no vehicle identity: it cannot be checked against this one",
                    given.display()
                ),
            }
        }
        None => match crate::identity::matching_builtin(&seen) {
            Some(b) => {
                if b != cost_tables::defaults::Builtin::Envelope {
                    eprintln!("ma-agent: flying the built-in library `{}`, characterized on this vehicle", b.name());
                }
                o.library = Some(PathBuf::from(b.name()));
            }
            None => eprintln!(
                "ma-agent: warning: no built-in library was characterized on this vehicle ({} {}, firmware {}): flying the bundled simulator's envelope library, whose predictions will be off; {how}",
                seen.autopilot, seen.mav_type, seen.firmware
            ),
        },
    }
    o
}
