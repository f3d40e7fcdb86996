//! The flight side of a campaign: state samples with the safety rules, repositioning,
//! and one trim or maneuver run.

use super::chain::{trim_fits, Pose};
use super::safety::SafetyBox;
use super::{CharacterizeOptions, PhaseTimes};
use crate::fly::{estimate, GIVE_UP_LINK};
use crate::guidance::Estimate;
use crate::link::Link;
use crate::supervisor::{Action, Event, LinkRules, Verdict};
use anyhow::{bail, Result};
use automaton::catalog::CatalogTrim;
use automaton::frame::wrap_pi;
use automaton::steady::{Band, BlockMeans, Settle};

/// The flight-side state of a campaign.
pub(super) struct Flyer<'a> {
    pub(super) link: &'a Link,
    pub(super) bx: SafetyBox,
    pub(super) alt_m: f64,
    pub(super) stop: tokio::sync::watch::Receiver<bool>,
    pub(super) ticks: tokio::sync::watch::Receiver<u64>,
    /// Unwrapped heading and the raw one it was unwrapped from.
    pub(super) heading: f64,
    pub(super) last_yaw: Option<f64>,
    /// Sum and count of state-sample intervals.
    pub(super) intervals: (f64, u64),
    pub(super) last_t: Option<f64>,
    /// The frame the catalogue is flown and measured in.
    pub(super) commander: crate::frame::Commander,
    /// The link's rules, as in `fly`.
    pub(super) rules: LinkRules,
    /// The last state sample in the command frame.
    pub(super) last_e: Option<Estimate>,
    /// Repositionings flown.
    pub(super) repositions: usize,
    /// Where the vehicle time went.
    pub(super) phases: PhaseTimes,
    /// How long the vehicle has been in the band of the trim it last settled in, at the
    /// last sample (0: not settled).
    pub(super) settled_for_s: f64,
}

/// How a maneuver run ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum RunEnd {
    /// Settled in the end trim's band: (T_p, dx, dy, dpsi).
    Settled([f64; 4]),
    /// Not settled within `max_maneuver_s`.
    NotSettled,
    /// Cut short, not settled yet: a moment more in the end trim, then braking, would
    /// have left the box. Nothing was measured; the run can be flown again from a start
    /// point that centres its path.
    NoRoom,
}

/// How a maneuver run starts: from a hover repositioned at `reposition_to` (None: from
/// here), in the start trim until settled in the band of `settle_in` or for its most
/// seconds (None: not waited for; not settled by then: the step comes at once), then
/// `hold_s` in it before the step, counted from the settling point (a settling is
/// confirmed only after the rules' hold and half the averaging window, which count; after
/// a repositioning or a trim run, from here).
#[derive(Clone, Copy, Debug)]
pub(super) struct Lead {
    pub(super) reposition_to: Option<(f64, f64)>,
    pub(super) settle_in: Option<(Band, f64)>,
    pub(super) hold_s: f64,
}

/// Why a campaign stopped early.
#[derive(Debug)]
pub(super) enum Halt {
    Interrupted,
    LeftBox(String),
    ModeChanged(Option<u32>),
    LinkLost,
}

impl std::fmt::Display for Halt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Halt::Interrupted => write!(f, "interrupted: commanded hover"),
            Halt::LeftBox(w) => write!(f, "left the safety box ({w}): commanded hover, then RTL"),
            Halt::ModeChanged(m) => write!(
                f,
                "the vehicle left GUIDED (mode {m:?}; the pilot took over?): stopped, no further commands"
            ),
            Halt::LinkLost => write!(f, "link lost for {:.0} s", GIVE_UP_LINK.as_secs_f64()),
        }
    }
}

impl<'a> Flyer<'a> {
    /// A campaign's flight on `link`, in `bx` at `alt_m`, stopped by `stop`, flown and
    /// measured in `frame`.
    pub(super) fn new(
        link: &'a Link,
        bx: SafetyBox,
        alt_m: f64,
        stop: tokio::sync::watch::Receiver<bool>,
        (frame, feedforward, shaping): (
            automaton::frame::CommandFrame,
            bool,
            Option<automaton::library::Shaping>,
        ),
    ) -> Self {
        Flyer {
            link,
            bx,
            alt_m,
            stop,
            ticks: link.ticks.clone(),
            heading: 0.0,
            last_yaw: None,
            intervals: (0.0, 0),
            last_t: None,
            commander: crate::frame::Commander::new(frame)
                .with_feedforward(feedforward)
                .with_shaping(shaping),
            rules: LinkRules::default(),
            last_e: None,
            repositions: 0,
            phases: PhaseTimes::default(),
            settled_for_s: 0.0,
        }
    }

    /// The next state sample in the command frame (the set-point answering it is the
    /// caller's), or why not.
    pub(super) async fn next(&mut self) -> Result<Estimate, Halt> {
        let e = self.next_measured().await?;
        let e = self.commander.estimate(e);
        self.heading += match self.last_yaw {
            Some(y) => wrap_pi(e.heading_rad - y),
            None => e.heading_rad,
        };
        self.last_yaw = Some(e.heading_rad);
        self.last_e = Some(e);
        Ok(e)
    }

    /// The next state sample as measured (heading: the nose), under the rules every flight
    /// on a vehicle follows (`supervisor::LinkRules`) and the campaign's own: leaving
    /// GUIDED ends it without another command, leaving the box hovers and ends it.
    async fn next_measured(&mut self) -> Result<Estimate, Halt> {
        loop {
            let event = tokio::select! {
                _ = self.stop.wait_for(|&s| s) => Event::Interrupt,
                r = tokio::time::timeout(crate::fly::STALE_STATE, self.ticks.changed()) => {
                    let heartbeat_age = self.link.heartbeat_age();
                    match r {
                        Err(_) => Event::Stale { heartbeat_age },
                        Ok(_) => Event::State {
                            estimate: estimate(self.link),
                            mode: self.link.mode(),
                            heartbeat_age,
                        },
                    }
                }
            };
            let mut said = Vec::new();
            let verdict = self.rules.assess(event, &mut said);
            let e = match verdict {
                Verdict::Interrupted => {
                    let _ = self.link.velocity_body(0.0, 0.0, 0.0, 0.0).await;
                    return Err(Halt::Interrupted);
                }
                Verdict::GiveUp => return Err(Halt::LinkLost),
                Verdict::NotGuided(mode) => return Err(Halt::ModeChanged(mode)),
                Verdict::Wait | Verdict::Hover | Verdict::Fly(None) => {
                    for a in said {
                        if let Action::Say(line) = a {
                            eprintln!("ma-agent: {line}");
                        }
                    }
                    if verdict == Verdict::Hover {
                        let _ = self.link.velocity_body(0.0, 0.0, 0.0, 0.0).await;
                    }
                    continue;
                }
                Verdict::Fly(Some(e)) => e,
            };
            if !self.bx.contains(&e) {
                let _ = self.link.velocity_body(0.0, 0.0, 0.0, 0.0).await;
                return Err(Halt::LeftBox(format!(
                    "at N {:.1} E {:.1} m, altitude {:.1} m",
                    e.north_m, e.east_m, e.alt_m
                )));
            }
            if let Some(t) = self.last_t {
                if e.t_s > t {
                    self.intervals.0 += e.t_s - t;
                    self.intervals.1 += 1;
                }
            }
            self.last_t = Some(e.t_s);
            return Ok(e);
        }
    }

    pub(super) fn dt_s(&self, nominal: f64) -> f64 {
        if self.intervals.1 < 20 {
            nominal
        } else {
            self.intervals.0 / self.intervals.1 as f64
        }
    }

    pub(super) async fn velocity(&mut self, c: &CatalogTrim, e: &Estimate) -> Result<()> {
        let vz = -(1.0 * (self.alt_m - e.alt_m)).clamp(-1.5, 1.5);
        self.commander
            .velocity(self.link, c.u_cmd, c.v_cmd, vz, c.r_cmd)
            .await
    }

    /// Fly to (north, east) at the campaign altitude, heading north, and hover there:
    /// within 1 m, under 0.3 m/s and 3 deg of heading for 1 s (vehicle time).
    pub(super) async fn reposition(
        &mut self,
        north_m: f64,
        east_m: f64,
    ) -> Result<Result<(), Halt>> {
        let target = crate::guidance::PositionTarget {
            north_m,
            east_m,
            alt_m: self.alt_m,
            heading_rad: 0.0,
        };
        let mut since: Option<f64> = None;
        let mut started: Option<f64> = None;
        let mut last_sent = f64::NEG_INFINITY;
        self.repositions += 1;
        loop {
            let e = match self.next_measured().await {
                Ok(e) => e,
                Err(h) => return Ok(Err(h)),
            };
            let t0 = *started.get_or_insert(e.t_s);
            if e.t_s - last_sent >= 0.2 {
                // Bounded as every set-point is: finite, and inside the box's reach.
                self.link
                    .position_target_within(target, self.bx.diagonal_m())
                    .await?;
                last_sent = e.t_s;
            }
            let close = (e.north_m - north_m).hypot(e.east_m - east_m) < 1.0
                && e.u_m_s.hypot(e.v_m_s) < 0.3
                && (e.alt_m - self.alt_m).abs() < 1.0
                && wrap_pi(e.heading_rad).abs() < 3f64.to_radians();
            match (close, since) {
                (true, None) => since = Some(e.t_s),
                (true, Some(s)) if e.t_s - s >= 1.0 => {
                    // The run's frame: the course (if any) starts north, as the nose is.
                    self.commander.restart_course(0.0, e.t_s);
                    self.phases.reposition += e.t_s - t0;
                    self.settled_for_s = 0.0;
                    return Ok(Ok(()));
                }
                (false, _) => since = None,
                _ => {}
            }
            if e.t_s - t0 > 120.0 {
                bail!("could not hover at the run's start N {north_m:.1} E {east_m:.1} m within 120 s");
            }
        }
    }

    /// Fly `c` for `secs` of vehicle time; the last sample and the time flown.
    pub(super) async fn hold(
        &mut self,
        c: &CatalogTrim,
        secs: f64,
    ) -> Result<Result<(Estimate, f64), Halt>> {
        let mut t0 = None;
        loop {
            let e = match self.next().await {
                Ok(e) => e,
                Err(h) => return Ok(Err(h)),
            };
            self.velocity(c, &e).await?;
            let flown = e.t_s - *t0.get_or_insert(e.t_s);
            if flown >= secs {
                return Ok(Ok((e, flown)));
            }
        }
    }

    /// Fly `c` until the samples settle in `band` ([`Settle`]: the centred 1-s average in
    /// it for the rules' hold), for at most `max_s`; the time flown, and whether it
    /// settled (then `settled_for_s` says since when).
    async fn settle_in(
        &mut self,
        c: &CatalogTrim,
        (band, max_s): (Band, f64),
        opts: &CharacterizeOptions,
    ) -> Result<Result<(f64, bool), Halt>> {
        let dt = self.dt_s(1.0 / opts.rate_hz);
        let n_max = (max_s / dt).round() as usize;
        let mut settle = Settle::new(band, dt, &opts.rules(), n_max + 400);
        let mut times = Vec::with_capacity(n_max + 400);
        loop {
            let e = match self.next().await {
                Ok(e) => e,
                Err(h) => return Ok(Err(h)),
            };
            self.velocity(c, &e).await?;
            times.push(e.t_s);
            let flown = e.t_s - times[0];
            if let Some(k) = settle.push(sample(&e)) {
                self.settled_for_s = e.t_s - times[k];
                return Ok(Ok((flown, true)));
            }
            if flown >= max_s {
                return Ok(Ok((flown, false)));
            }
        }
    }
}

impl Flyer<'_> {
    /// One trim run: from a hover at `start` (None: from here), `settle_s` in the trim,
    /// then its 1-s block means over `window_s`; while those are not steady
    /// ([`automaton::steady::Rules::steady`]) the window slides on by a block, for at most
    /// `max_maneuver_s` more and while the box has room. The window's blocks, and whether
    /// they were steady.
    pub(super) async fn trim_run(
        &mut self,
        t: &CatalogTrim,
        start: Option<(f64, f64)>,
        opts: &CharacterizeOptions,
    ) -> Result<Result<(Vec<[f64; 3]>, bool), Halt>> {
        if let Some((n, e)) = start {
            if let Err(h) = self.reposition(n, e).await? {
                return Ok(Err(h));
            }
        }
        self.settled_for_s = 0.0;
        let e = match self.hold(t, opts.settle_s).await? {
            Ok((e, flown)) => {
                self.phases.trim_settle += flown;
                e
            }
            Err(h) => return Ok(Err(h)),
        };
        let t_window = e.t_s;
        let rules = opts.rules();
        let mut means = BlockMeans::new(self.dt_s(1.0 / opts.rate_hz));
        let mut t_end = e.t_s + opts.window_s;
        let give_up = t_end + opts.max_maneuver_s;
        let mut window = None;
        loop {
            let e = match self.next().await {
                Ok(e) => e,
                Err(h) => return Ok(Err(h)),
            };
            self.velocity(t, &e).await?;
            if e.t_s > t_end {
                let blocks = means.blocks();
                let n = *window.get_or_insert(blocks.len());
                let last = &blocks[blocks.len() - n..];
                let steady = rules.steady(last);
                let room = trim_fits(&self.bx, Some(Pose::of(&e)), t, 1.0);
                if steady || e.t_s > give_up || !room {
                    self.phases.trim_window += e.t_s - t_window;
                    return Ok(Ok((last.to_vec(), steady)));
                }
                t_end += 1.0;
            }
            means.push(sample(&e));
        }
    }

    /// A maneuver run's start in trim `a`, as `lead` says: the sample the step answers.
    async fn lead_in(
        &mut self,
        a: &CatalogTrim,
        lead: Lead,
        opts: &CharacterizeOptions,
    ) -> Result<Result<Estimate, Halt>> {
        if let Some((n, e)) = lead.reposition_to {
            if let Err(h) = self.reposition(n, e).await? {
                return Ok(Err(h));
            }
        }
        let mut settled = true;
        if let Some(settle) = lead.settle_in {
            match self.settle_in(a, settle, opts).await? {
                Ok((flown, s)) => {
                    self.phases.start_settle += flown;
                    settled = s;
                }
                Err(h) => return Ok(Err(h)),
            }
        }
        // Not settled within its most: the step comes now, as after `--settle` in the start
        // trim without chaining.
        let hold_s = if settled {
            (lead.hold_s - self.settled_for_s).max(0.0)
        } else {
            0.0
        };
        self.settled_for_s = 0.0;
        Ok(match self.hold(a, hold_s).await? {
            Ok((e, flown)) => {
                self.phases.start_hold += flown;
                Ok(e)
            }
            Err(h) => Err(h),
        })
    }

    /// One maneuver run: started in trim `a` as `lead` says, then the step to `b` (the
    /// course stepping by `step_rad` first) until the samples settle in `band`
    /// ([`Settle`]), for at most `max_maneuver_s` and while the box has room.
    pub(super) async fn maneuver_run(
        &mut self,
        (a, b): (&CatalogTrim, &CatalogTrim),
        step_rad: f64,
        band: Band,
        lead: Lead,
        opts: &CharacterizeOptions,
    ) -> Result<Result<RunEnd, Halt>> {
        let e0 = match self.lead_in(a, lead, opts).await? {
            Ok(e) => e,
            Err(h) => return Ok(Err(h)),
        };
        // The step: the end trim's set-point answers the sample e0, about the course
        // stepped by the maneuver's course step (if any), which its dpsi includes.
        let psi0 = self.heading;
        if step_rad != 0.0 {
            self.commander.step_course(step_rad);
            self.heading += step_rad;
            self.last_yaw = self.last_yaw.map(|y| wrap_pi(y + step_rad));
        }
        self.velocity(b, &e0).await?;
        let t0 = e0.t_s;
        let (s0, c0) = psi0.sin_cos();
        let dt = self.dt_s(1.0 / opts.rate_hz);
        let n_max = (opts.max_maneuver_s / dt).round() as usize;
        let mut settle = Settle::new(band, dt, &opts.rules(), n_max + 400);
        let mut poses: Vec<[f64; 4]> = Vec::with_capacity(n_max + 400);
        loop {
            let e = match self.next().await {
                Ok(e) => e,
                Err(h) => return Ok(Err(h)),
            };
            self.velocity(b, &e).await?;
            let (dn, de) = (e.north_m - e0.north_m, e.east_m - e0.east_m);
            poses.push([
                e.t_s - t0,
                c0 * dn + s0 * de,
                -s0 * dn + c0 * de,
                self.heading - psi0,
            ]);
            if let Some(k) = settle.push(sample(&e)) {
                self.phases.maneuver += poses[k][0];
                self.settled_for_s = e.t_s - t0 - poses[k][0];
                self.phases.confirm += self.settled_for_s;
                return Ok(Ok(RunEnd::Settled(poses[k])));
            }
            if settle.gave_up(n_max) || poses.len() > n_max + settle.lookahead() + 10 {
                self.phases.confirm += e.t_s - t0;
                return Ok(Ok(RunEnd::NotSettled));
            }
            if !trim_fits(&self.bx, Some(Pose::of(&e)), b, ROOM_S) {
                self.phases.confirm += e.t_s - t0;
                return Ok(Ok(RunEnd::NoRoom));
            }
        }
    }
}

/// The flight in the end trim, then braking, that a maneuver run still unsettled keeps room
/// for in the box, s (checked at every sample, with `chain`'s prediction).
const ROOM_S: f64 = 0.5;

/// (u, v, r) of a state sample.
fn sample(e: &Estimate) -> [f64; 3] {
    [e.u_m_s, e.v_m_s, e.r_rad_s]
}
