//! Offline side of the maneuver automaton: the value iteration (`bellman`), the
//! provisional library (`provisional`), the default library (`defaults`), the table cache
//! (`cache`), the pass-through tables (`passthrough`) and the figures (`figures`). The `cost-tables` binary is a thin CLI over
//! these.

pub mod bellman;
pub mod cache;
pub mod defaults;
pub mod figures;
pub mod passthrough;
pub mod provisional;
pub mod reference;

pub use bellman::{solve, solve_from, solve_with_terminal, SolveError, Stats};
