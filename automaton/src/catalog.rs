//! The project's primitive catalogue: which 20 trims and 48 maneuvers the automaton has,
//! by id, meaning and velocity-control-system commands. The numbers that describe how the
//! vehicle flies them (means and maximal deviations) live in a library file; this is what
//! a library is made *of*, shared by the provisional generator (`cost-tables library`) and
//! the simulator's characterization (`xcell-sim characterize`).
//!
//! The ids and meanings keep the paper's sample rows (Schouwenaars et al. 2003, Tables 1
//! and 2): trims 1, 3, 4, 6, 8, 9, 13, 20 and maneuvers 3, 15, 17, 18, 20, 30, 41, 48 with
//! the same from/to trims.

mod course;
pub use course::*;

/// (id, description, u_cmd, v_cmd, r_cmd)
pub const TRIMS: [(u32, &str, f64, f64, f64); 20] = [
    (1, "hover", 0.0, 0.0, 0.0),
    (2, "backward at 1 m/s", -1.0, 0.0, 0.0),
    (3, "forward at 1 m/s", 1.0, 0.0, 0.0),
    (4, "forward at 3 m/s", 3.0, 0.0, 0.0),
    (5, "forward at 2 m/s", 2.0, 0.0, 0.0),
    (6, "right sideways at 1 m/s", 0.0, 1.0, 0.0),
    (7, "slow forward at 0.5 m/s", 0.5, 0.0, 0.0),
    (8, "left sideways at 1 m/s", 0.0, -1.0, 0.0),
    (9, "right turn on the spot", 0.0, 0.0, 0.2),
    (10, "left turn on the spot", 0.0, 0.0, -0.2),
    (11, "fast right turn on the spot", 0.0, 0.0, 1.2),
    (12, "fast left turn on the spot", 0.0, 0.0, -1.2),
    (13, "right turn at 1 m/s", 1.0, 0.0, 0.2),
    (14, "left turn at 1 m/s", 1.0, 0.0, -0.2),
    (15, "sharp right turn at 1 m/s", 1.0, 0.0, 1.2),
    (16, "sharp left turn at 1 m/s", 1.0, 0.0, -1.2),
    (17, "right turn at 3 m/s", 3.0, 0.0, 0.2),
    (18, "left turn at 3 m/s (slow)", 3.0, 0.0, -0.2),
    (19, "sharp right turn at 3 m/s", 3.0, 0.0, 1.2),
    (20, "left turn at 3 m/s", 3.0, 0.0, -1.2),
];

/// (id, description, from, to)
pub const MANEUVERS: [(u32, &str, u32, u32); 48] = [
    (1, "hover to forward 1 m/s", 1, 3),
    (2, "hover to forward 2 m/s", 1, 5),
    (3, "hover to forward", 1, 4),
    (4, "hover to backward", 1, 2),
    (5, "hover to right sideways", 1, 6),
    (6, "hover to left sideways", 1, 8),
    (7, "hover to slow forward", 1, 7),
    (8, "backward to hover", 2, 1),
    (9, "forward 2 m/s to hover", 5, 1),
    (10, "forward 3 m/s to hover", 4, 1),
    (11, "right sideways to hover", 6, 1),
    (12, "left sideways to hover", 8, 1),
    (13, "slow forward to hover", 7, 1),
    (14, "fast right turn on the spot to hover", 11, 1),
    (15, "forward to hover", 3, 1),
    (16, "forward 1 to 2 m/s", 3, 5),
    (17, "forward acceleration", 3, 4),
    (18, "forward to right sideways", 3, 6),
    (19, "forward to left sideways", 3, 8),
    (20, "forward to slow right turn", 3, 13),
    (21, "forward 2 to 1 m/s", 5, 3),
    (22, "forward 2 to 3 m/s", 5, 4),
    (23, "forward 3 to 2 m/s", 4, 5),
    (24, "forward 3 to 1 m/s", 4, 3),
    (25, "right sideways to forward", 6, 3),
    (26, "left sideways to forward", 8, 3),
    (27, "fast left turn on the spot to hover", 12, 1),
    (28, "forward to slow right turn at 3 m/s", 4, 17),
    (29, "forward to slow left turn at 3 m/s", 4, 18),
    (30, "forward to sharp left turn", 4, 20),
    (31, "forward to sharp right turn", 4, 19),
    (32, "forward to slow left turn", 3, 14),
    (33, "forward to sharp right turn at 1 m/s", 3, 15),
    (34, "forward to sharp left turn at 1 m/s", 3, 16),
    (35, "hover to right turn on the spot", 1, 9),
    (36, "hover to left turn on the spot", 1, 10),
    (37, "hover to fast right turn on the spot", 1, 11),
    (38, "hover to fast left turn on the spot", 1, 12),
    (39, "right turn on the spot to hover", 9, 1),
    (40, "left turn on the spot to hover", 10, 1),
    (41, "slow right turn to forward", 13, 3),
    (42, "slow left turn to forward", 14, 3),
    (43, "sharp right turn at 1 m/s to forward", 15, 3),
    (44, "sharp left turn at 1 m/s to forward", 16, 3),
    (45, "slow right turn at 3 m/s to forward", 17, 4),
    (46, "slow left turn at 3 m/s to forward", 18, 4),
    (47, "sharp right turn to forward", 19, 4),
    (48, "sharp left turn to forward", 20, 4),
];

/// The maneuvers printed in the paper's Table 2, as (id, from, to): every library must keep
/// them with the same meaning.
pub const PAPER_SAMPLE_MANEUVERS: [(u32, u32, u32); 8] = [
    (3, 1, 4),
    (15, 3, 1),
    (17, 3, 4),
    (18, 3, 6),
    (20, 3, 13),
    (30, 4, 20),
    (41, 13, 3),
    (48, 20, 4),
];

/// Trims printed in the paper's Table 1.
pub const PAPER_SAMPLE_TRIMS: [u32; 8] = [1, 3, 4, 6, 8, 9, 13, 20];

/// One trim of a catalogue: id, meaning and the velocity-control-system commands.
#[derive(Clone, Debug, PartialEq)]
pub struct CatalogTrim {
    pub id: u32,
    pub description: String,
    pub u_cmd: f64,
    pub v_cmd: f64,
    pub r_cmd: f64,
}

/// One maneuver of a catalogue: id, meaning, start and end trim ids, and the course step
/// at its start (course frame only, deg; 0 for the others: see
/// [`crate::library::Maneuver::course_step_deg`]).
#[derive(Clone, Debug, PartialEq)]
pub struct CatalogManeuver {
    pub id: u32,
    pub description: String,
    pub from: u32,
    pub to: u32,
    pub course_step_deg: f64,
}

/// Which primitives a library is made of: the input of a characterization campaign.
#[derive(Clone, Debug, PartialEq)]
pub struct Catalog {
    /// The library name the campaign writes (`meta.name`; table cache files key on it).
    pub name: String,
    pub trims: Vec<CatalogTrim>,
    pub maneuvers: Vec<CatalogManeuver>,
    /// The frame its trims are flown and measured in (the library's `meta.command_frame`).
    pub frame: crate::frame::CommandFrame,
}

/// Forward speeds of the full-envelope catalogue, m/s: creep for the last metre, the
/// paper's 0.5-3 m/s, and the fast range up to the 10 m/s of ArduPilot's WPNAV_SPEED.
pub const ENVELOPE_FORWARD_M_S: [f64; 8] = [0.2, 0.5, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0];
/// Largest bank of the envelope's coordinated turns, rad (30 deg: the ANGLE_MAX of the
/// simulated vehicle, less room for the velocity loop). Tried at stop 24: 0.47 rad (a
/// lateral 5 m/s^2, ArduPilot's default WPNAV_ACCEL_C) fails the attitude loop's 6-dB
/// margin (the 5 m/s turn's entry did not settle in 5 of 16 runs with its gains doubled);
/// 0.44 rad passes every margin but flies the 200-seed mission scenario no faster (robust
/// with the pass-through family 32.23 s against 32.14 s). Corner maneuvers (from each
/// speed straight into the fastest turn of the next speed down and back, turns to and from
/// hover, reversals through the fast turns on the spot) are in [`Catalog::envelope`] where
/// they pass the margins; the rest are listed in [`ENVELOPE_CORNERS_SCREENED_OUT`].
pub const ENVELOPE_MAX_BANK_RAD: f64 = 0.4;
/// Forward speeds from which the envelope enters its fast turns on the spot, and to which
/// it leaves them, m/s (the reversal corners of [`Catalog::envelope`]).
pub const ENVELOPE_REVERSAL_M_S: [f64; 4] = [1.0, 2.0, 3.0, 5.0];
/// Corner maneuvers left out of [`Catalog::envelope`]: (from speed, into the fastest turn
/// at speed, side: 1 right, -1 left). Screened at stop 24 one by one, 16 runs per check,
/// every loop's gains times 2 and 0.5 and 6 steps of extra sensor lag (`ONE_BY_ONE=1
/// CATALOG=envelope-corners SCALE=attitude:2 target/release/examples/tune '{}' 16`): the
/// slowing entries into the right turns at 2, 3, 5 and 7 m/s left 2, 11, 12 and 10 of 16
/// runs unsettled with the attitude gains doubled, the left ones at 5 and 7 m/s 1 of 16
/// each; hover into the right 2 m/s turn 2 of 16 (doubled), into the right 1 m/s one 1
/// of 16 (halved). Stop 25, the whole envelope in one campaign per check: the entry into
/// the left 2 m/s turn left 1 of 16 runs unsettled with the attitude gains halved. Every
/// other corner candidate passes every check, the reversals too.
pub const ENVELOPE_CORNERS_SCREENED_OUT: [(f64, f64, f64); 9] = [
    (3.0, 2.0, 1.0),
    (3.0, 2.0, -1.0),
    (5.0, 3.0, 1.0),
    (7.0, 5.0, 1.0),
    (10.0, 7.0, 1.0),
    (7.0, 5.0, -1.0),
    (10.0, 7.0, -1.0),
    (0.0, 2.0, 1.0),
    (0.0, 1.0, 1.0),
];
/// Turn rates of the envelope's turns, rad/s, before the bank limit. The fast one is
/// 1.5 rad/s (86 deg/s), inside ArduPilot's default ATC_RATE_Y_MAX of 90 deg/s: against
/// 1.2 rad/s, the 200-seed mission scenario (`ma-agent eval --scenario missions --library
/// envelope --pass-family`) flies 0.27 s faster with the pass-through family [-0.02, 0.54]
/// and 0.58 s [0.20, 0.96] with the look-ahead.
pub const ENVELOPE_TURN_RATES_RAD_S: [f64; 2] = [0.2, 1.5];
/// From 3 m/s on the fast turn is at most the paper's sharp turn, 1.2 rad/s: at 3 m/s the
/// bank limit alone would allow 1.38 rad/s, whose entry does not settle in every run with
/// the attitude gains doubled (the margin `autopilot` states).
pub const ENVELOPE_FAST_TURN_FROM_3_M_S_RAD_S: f64 = 1.2;

impl Catalog {
    /// The paper's catalogue ([`TRIMS`], [`MANEUVERS`]): the reproduction's library.
    pub fn paper() -> Catalog {
        Catalog {
            name: "xcell".into(),
            trims: TRIMS
                .iter()
                .map(|&(id, d, u, v, r)| CatalogTrim {
                    id,
                    description: d.into(),
                    u_cmd: u,
                    v_cmd: v,
                    r_cmd: r,
                })
                .collect(),
            maneuvers: MANEUVERS
                .iter()
                .map(|&(id, d, from, to)| CatalogManeuver {
                    id,
                    description: d.into(),
                    from,
                    to,
                    course_step_deg: 0.0,
                })
                .collect(),
            frame: crate::frame::CommandFrame::Body,
        }
    }

    /// The full-envelope catalogue for users: hover; forward trims from a 0.2 m/s creep to
    /// 10 m/s ([`ENVELOPE_FORWARD_M_S`]); backward and sideways at 1 m/s and sideways creeps;
    /// turns on the spot at 0.2 and 1.5 rad/s; coordinated turns left and right at 1, 3, 5,
    /// 7 and 10 m/s, at 0.2 and 1.5 rad/s where the bank stays under
    /// [`ENVELOPE_MAX_BANK_RAD`] (else at the bank limit, r = g tan(bank) / u, and once).
    /// Maneuvers: up and down the forward ladder one step, and two steps from 1 m/s up;
    /// hover to every speed, every speed to hover, each turn from and to the straight trim
    /// of its speed, and the hover-based ones (turns on the spot, sideways, backward).
    pub fn envelope() -> Catalog {
        let mut trims: Vec<CatalogTrim> = Vec::new();
        let mut add = |d: String, u: f64, v: f64, r: f64| -> u32 {
            let id = trims.len() as u32 + 1;
            trims.push(CatalogTrim {
                id,
                description: d,
                u_cmd: u,
                v_cmd: v,
                r_cmd: r,
            });
            id
        };
        let hover = add("hover".into(), 0.0, 0.0, 0.0);
        let forward: Vec<u32> = ENVELOPE_FORWARD_M_S
            .iter()
            .map(|&u| add(format!("forward at {u} m/s"), u, 0.0, 0.0))
            .collect();
        let around_hover = [
            add("backward at 1 m/s".into(), -1.0, 0.0, 0.0),
            add("right sideways at 1 m/s".into(), 0.0, 1.0, 0.0),
            add("left sideways at 1 m/s".into(), 0.0, -1.0, 0.0),
            add("right sideways creep at 0.2 m/s".into(), 0.0, 0.2, 0.0),
            add("left sideways creep at 0.2 m/s".into(), 0.0, -0.2, 0.0),
            add("right turn on the spot".into(), 0.0, 0.0, 0.2),
            add("left turn on the spot".into(), 0.0, 0.0, -0.2),
            add("fast right turn on the spot".into(), 0.0, 0.0, 1.5),
            add("fast left turn on the spot".into(), 0.0, 0.0, -1.5),
        ];
        // Coordinated turns: (trim id, straight trim id at the same speed).
        let mut turns: Vec<(u32, u32)> = Vec::new();
        for (k, &u) in ENVELOPE_FORWARD_M_S.iter().enumerate() {
            if u < 1.0 {
                continue;
            }
            let r_bank = (9.81 * ENVELOPE_MAX_BANK_RAD.tan() / u * 100.0).floor() / 100.0;
            let cap = if u >= 3.0 {
                ENVELOPE_FAST_TURN_FROM_3_M_S_RAD_S
            } else {
                f64::INFINITY
            };
            let mut rates: Vec<f64> = ENVELOPE_TURN_RATES_RAD_S
                .iter()
                .map(|&r| r.min(r_bank).min(cap))
                .collect();
            rates.dedup();
            for r in rates {
                for (side, sign) in [("right", 1.0), ("left", -1.0)] {
                    let id = add(
                        format!("{side} turn at {u} m/s, {r} rad/s"),
                        u,
                        0.0,
                        sign * r,
                    );
                    turns.push((id, forward[k]));
                }
            }
        }
        let mut c = Catalog {
            name: "xcell-envelope".into(),
            trims,
            maneuvers: Vec::new(),
            frame: crate::frame::CommandFrame::Body,
        };
        let mut link = |from: u32, to: u32| c.link(from, to);
        for (k, &u) in ENVELOPE_FORWARD_M_S.iter().enumerate() {
            if u <= 3.0 {
                link(hover, forward[k]);
            }
            link(forward[k], hover);
            if k + 1 < forward.len() {
                link(forward[k], forward[k + 1]);
                link(forward[k + 1], forward[k]);
            }
        }
        for &t in &around_hover {
            link(hover, t);
            link(t, hover);
        }
        for &(turn, straight) in &turns {
            link(straight, turn);
            link(turn, straight);
        }
        // Longer speed changes (appended, so the ids above stay): hover to every speed above
        // 3 m/s and two ladder steps at once from 1 m/s up, so that the velocity loop's
        // ramp, not a settle in every trim on the way, sets the time to reach speed.
        for (k, &u) in ENVELOPE_FORWARD_M_S.iter().enumerate() {
            if u > 3.0 {
                link(hover, forward[k]);
            }
            if u >= 1.0 && k + 2 < forward.len() {
                link(forward[k], forward[k + 2]);
                link(forward[k + 2], forward[k]);
            }
        }
        // Corner maneuvers that passed the screening (appended, so the ids above stay).
        for (from, to) in c.corner_candidates() {
            if !c.screened_out(from, to) {
                c.link(from, to);
            }
        }
        c
    }

    /// Appends the maneuver `from` -> `to` (trim ids), numbered after the last and named
    /// "FROM to TO" from the trims' descriptions.
    fn link(&mut self, from: u32, to: u32) {
        self.link_stepped(from, to, 0.0);
    }

    /// As [`Catalog::link`], with the course stepping by `step_deg` at the start (named
    /// "FROM to TO, course +STEP deg").
    fn link_stepped(&mut self, from: u32, to: u32, step_deg: f64) {
        let name = |id: u32| {
            self.trim(id)
                .map_or_else(|| format!("trim {id}"), |t| t.description.clone())
        };
        let mut description = format!("{} to {}", name(from), name(to));
        if step_deg != 0.0 {
            description += &format!(", course {step_deg:+} deg");
        }
        self.maneuvers.push(CatalogManeuver {
            id: self.maneuvers.len() as u32 + 1,
            description,
            from,
            to,
            course_step_deg: step_deg,
        });
    }

    /// Corner maneuvers (see [`ENVELOPE_MAX_BANK_RAD`]'s note), as (from, to) trim ids of
    /// [`Catalog::envelope`]'s trims: from each forward speed straight into the fastest turn
    /// of the next speed down and back out to it, the 1-3 m/s fastest turns to hover, hover
    /// into the 1 and 2 m/s ones; and reversals, from 1-5 m/s straight into the fast turns
    /// on the spot (slowing while yawing) and out of them straight to 1-5 m/s.
    fn corner_candidates(&self) -> Vec<(u32, u32)> {
        let straight = |u: f64| {
            self.trims
                .iter()
                .find(|t| t.u_cmd == u && t.v_cmd == 0.0 && t.r_cmd == 0.0)
                .map(|t| t.id)
                .expect("the envelope's forward ladder")
        };
        let hover = straight(0.0);
        let mut links: Vec<(u32, u32)> = Vec::new();
        for (k, &u) in ENVELOPE_FORWARD_M_S.iter().enumerate() {
            let fastest = self
                .trims
                .iter()
                .filter(|t| t.u_cmd == u && t.v_cmd == 0.0 && t.r_cmd != 0.0)
                .map(|t| t.r_cmd.abs())
                .fold(0.0, f64::max);
            if u < 1.0 || fastest <= ENVELOPE_TURN_RATES_RAD_S[0] {
                continue;
            }
            for t in self
                .trims
                .iter()
                .filter(|t| t.u_cmd == u && t.v_cmd == 0.0 && t.r_cmd.abs() == fastest)
            {
                if let Some(&faster) = ENVELOPE_FORWARD_M_S.get(k + 1) {
                    links.push((straight(faster), t.id));
                    links.push((t.id, straight(faster)));
                }
                if u <= 3.0 {
                    links.push((t.id, hover));
                }
                if u <= 2.0 {
                    links.push((hover, t.id));
                }
            }
        }
        let spot = self.trims.iter().filter(|t| {
            t.u_cmd == 0.0 && t.v_cmd == 0.0 && t.r_cmd.abs() > ENVELOPE_TURN_RATES_RAD_S[0]
        });
        for s in spot {
            for u in ENVELOPE_REVERSAL_M_S {
                links.push((straight(u), s.id));
            }
            for u in ENVELOPE_REVERSAL_M_S {
                links.push((s.id, straight(u)));
            }
        }
        links
    }

    /// Whether the corner maneuver `from` -> `to` failed the screening
    /// ([`ENVELOPE_CORNERS_SCREENED_OUT`]).
    fn screened_out(&self, from: u32, to: u32) -> bool {
        let (Some(a), Some(b)) = (self.trim(from), self.trim(to)) else {
            return false;
        };
        ENVELOPE_CORNERS_SCREENED_OUT
            .iter()
            .any(|&(ua, ub, side)| a.u_cmd == ua && b.u_cmd == ub && b.r_cmd * side > 0.0)
    }

    /// The corner candidates that failed the screening, not a shipped library:
    /// [`Catalog::envelope`] (which holds those that passed) plus the
    /// [`ENVELOPE_CORNERS_SCREENED_OUT`] ones, appended so the envelope's ids stay. For
    /// screening them again one by one against the margins (`ONE_BY_ONE=1
    /// CATALOG=envelope-corners SCALE=attitude:2 target/release/examples/tune '{}' 16`).
    pub fn envelope_corners() -> Catalog {
        let mut c = Catalog::envelope();
        c.name = "xcell-envelope-corners".into();
        for (from, to) in c.corner_candidates() {
            if c.screened_out(from, to) {
                c.link(from, to);
            }
        }
        c
    }

    /// The names [`Catalog::by_name`] knows.
    pub const NAMES: [&'static str; 8] = [
        "paper",
        "envelope",
        "envelope-corners",
        "course",
        "course-fast",
        "course-fine",
        "course-starts",
        "course-wide",
    ];

    /// A catalogue by name: `paper`, `envelope`, `envelope-corners` (candidates), `course`
    /// `course-fast`, `course-fine`, `course-starts` or `course-wide`.
    pub fn by_name(name: &str) -> Option<Catalog> {
        match name {
            "paper" => Some(Catalog::paper()),
            "envelope" => Some(Catalog::envelope()),
            "envelope-corners" => Some(Catalog::envelope_corners()),
            "course" => Some(Catalog::course()),
            "course-fast" => Some(Catalog::course_fast()),
            "course-fine" => Some(Catalog::course_fine()),
            "course-starts" => Some(Catalog::course_starts()),
            "course-wide" => Some(Catalog::course_wide()),
            _ => None,
        }
    }

    pub fn trim(&self, id: u32) -> Option<&CatalogTrim> {
        self.trims.iter().find(|t| t.id == id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_catalogue_holds_the_paper_samples() {
        for (id, from, to) in PAPER_SAMPLE_MANEUVERS {
            assert!(
                MANEUVERS
                    .iter()
                    .any(|&(i, _, f, t)| (i, f, t) == (id, from, to)),
                "maneuver {id}"
            );
        }
        for id in PAPER_SAMPLE_TRIMS {
            assert!(TRIMS.iter().any(|t| t.0 == id), "trim {id}");
        }
    }

    #[test]
    fn the_corner_candidates_extend_the_envelope_without_renumbering_it() {
        let (base, c) = (Catalog::envelope(), Catalog::envelope_corners());
        assert_eq!(c.trims, base.trims);
        assert_eq!(c.maneuvers[..base.maneuvers.len()], base.maneuvers[..]);
        let extra = &c.maneuvers[base.maneuvers.len()..];
        // The screened-out ones only, each a slowing entry into a turn.
        assert_eq!(
            extra.len(),
            ENVELOPE_CORNERS_SCREENED_OUT.len(),
            "{extra:?}"
        );
        for (k, m) in extra.iter().enumerate() {
            assert_eq!(m.id as usize, base.maneuvers.len() + k + 1);
            let (a, b) = (c.trim(m.from).unwrap(), c.trim(m.to).unwrap());
            assert!(
                a.r_cmd == 0.0 && b.r_cmd != 0.0 && a.u_cmd > b.u_cmd - 2.5,
                "{m:?}"
            );
        }
        // The envelope holds the rest: per side, into and out of the fastest turn at 1, 2,
        // 3, 5, 7 m/s from the next speed up (10), to hover from the 1-3 m/s ones (3),
        // from hover into 1-2 (2); into the fast turn on the spot from 1-5 m/s (4) and out
        // of it to 1-5 m/s (4).
        assert_eq!(
            base.maneuvers.len(),
            104 + 2 * (10 + 3 + 2 + 4 + 4) - extra.len()
        );
    }

    #[test]
    fn the_envelope_reaches_10_m_s_with_creeps_and_coordinated_turns() {
        let c = Catalog::envelope();
        let fastest = c.trims.iter().map(|t| t.u_cmd).fold(0.0, f64::max);
        assert_eq!(fastest, 10.0);
        assert!(c.trims.iter().any(|t| t.u_cmd == 0.2 && t.r_cmd == 0.0));
        for t in &c.trims {
            // every coordinated turn within the bank limit
            let bank = (t.u_cmd * t.r_cmd / 9.81).atan().abs();
            assert!(bank <= ENVELOPE_MAX_BANK_RAD + 1e-9, "{t:?}");
        }
        // ids are 1..n, every maneuver links existing trims, every trim can be left and
        // entered
        for (k, t) in c.trims.iter().enumerate() {
            assert_eq!(t.id, k as u32 + 1);
            assert!(c.maneuvers.iter().any(|m| m.from == t.id), "{t:?}");
            assert!(c.maneuvers.iter().any(|m| m.to == t.id), "{t:?}");
        }
        for m in &c.maneuvers {
            assert!(c.trim(m.from).is_some() && c.trim(m.to).is_some(), "{m:?}");
        }
        let paper = Catalog::paper();
        assert_eq!((paper.trims.len(), paper.maneuvers.len()), (20, 48));
    }
}
