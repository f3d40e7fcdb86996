//! The maneuver automaton of Schouwenaars, Mettler, Feron and How (ACC 2003), as plain
//! synchronous code: the primitive library, the hybrid motion model, the reduced state
//! grid, the cost-table file, the online policy and the open-loop planner.
//!
//! Frames and angles follow `frame` (NED world, body FRD, heading clockwise from north).
//! Nothing here does I/O except loading and saving files on request, and nothing is
//! async.

pub mod catalog;
pub mod frame;
pub mod grid;
pub mod library;
pub mod model;
pub mod perturbation;
pub mod plan;
pub mod policy;
pub mod refine;
pub mod steady;
pub mod table;

pub use frame::{Motion, Pose};
pub use grid::GridSpec;
pub use library::{Library, LibraryError};
pub use perturbation::{Expectation, PolicyKind, PolicySpec, Risk};
pub use policy::{Action, Decision, Policy};
pub use table::{CostTable, SolverSettings, TableError, TableHeader};
