//! The project's primitive catalogue: which 20 trims and 48 maneuvers the automaton has,
//! by id, meaning and velocity-control-system commands. The numbers that describe how the
//! vehicle flies them (means and maximal deviations) live in a library file; this is what
//! a library is made *of*, shared by the provisional generator (`cost-tables library`) and
//! the simulator's characterization (`xcell-sim characterize`).
//!
//! The ids and meanings keep the paper's sample rows (Schouwenaars et al. 2003, Tables 1
//! and 2): trims 1, 3, 4, 6, 8, 9, 13, 20 and maneuvers 3, 15, 17, 18, 20, 30, 41, 48 with
//! the same from/to trims.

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
}
