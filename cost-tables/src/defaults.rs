//! The default library, grid and policies, and the on-disk cache of default tables
//! ("build on first use": a table is built the first time it is needed and reused while
//! the library and the settings are unchanged).

use std::path::{Path, PathBuf};

use automaton::table::Terminal;
use automaton::{CostTable, GridSpec, Library, PolicySpec, SolverSettings};

/// Default primitive library of the reproduction, `cost-tables` and `ma-agent eval`: the
/// paper's 20 trims and 48 maneuvers up to 3 m/s (relative to the repository root).
pub const DEFAULT_LIBRARY: &str = "cost-tables/library/xcell.toml";
/// Default library of `ma-agent fly`: the full envelope up to 10 m/s.
pub const DEFAULT_FLIGHT_LIBRARY: &str = "cost-tables/library/xcell-envelope.toml";
pub const DEFAULT_DMAX_M: f64 = 40.0;
pub const DEFAULT_DD_M: f64 = 0.25;
pub const DEFAULT_BEARINGS: usize = 72;
pub const DEFAULT_RADIUS_M: f64 = 0.5;

/// The repository root (this crate's parent directory).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("crate has a parent")
        .to_owned()
}

/// Resolves the default library path.
pub fn default_library_path() -> PathBuf {
    repo_root().join(DEFAULT_LIBRARY)
}

/// Resolves the default flight library path.
pub fn default_flight_library_path() -> PathBuf {
    repo_root().join(DEFAULT_FLIGHT_LIBRARY)
}

/// The libraries built into the binaries, so that an installed or copied binary needs no
/// checkout: the same bytes as the files under `cost-tables/library/`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Builtin {
    /// The paper's 20 trims and 48 maneuvers (`xcell.toml`).
    Paper,
    /// The full envelope up to 10 m/s (`xcell-envelope.toml`).
    Envelope,
    /// The full envelope catalogue characterized on ArduPilot's trad-heli SITL over
    /// MAVLink (`ardupilot-heli.toml`, `ma-agent characterize --connect`).
    ArduPilotHeli,
}

impl Builtin {
    pub fn name(self) -> &'static str {
        match self {
            Builtin::Paper => "paper",
            Builtin::Envelope => "envelope",
            Builtin::ArduPilotHeli => "ardupilot-heli",
        }
    }

    pub fn text(self) -> &'static str {
        match self {
            Builtin::Paper => include_str!("../library/xcell.toml"),
            Builtin::Envelope => include_str!("../library/xcell-envelope.toml"),
            Builtin::ArduPilotHeli => include_str!("../library/ardupilot-heli.toml"),
        }
    }

    pub fn load(self) -> Result<Library, automaton::library::LibraryError> {
        let file = match self {
            Builtin::Paper => "xcell.toml (built in)",
            Builtin::Envelope => "xcell-envelope.toml (built in)",
            Builtin::ArduPilotHeli => "ardupilot-heli.toml (built in)",
        };
        Library::parse(self.text(), Path::new(file))
    }
}

/// The library a command line names: `paper` or `envelope` (built in), else a file; none:
/// `default`.
pub fn load_library(
    arg: Option<&Path>,
    default: Builtin,
) -> Result<Library, automaton::library::LibraryError> {
    match arg {
        None => default.load(),
        Some(p) if p == Path::new(Builtin::Paper.name()) => Builtin::Paper.load(),
        Some(p) if p == Path::new(Builtin::Envelope.name()) => Builtin::Envelope.load(),
        Some(p) if p == Path::new(Builtin::ArduPilotHeli.name()) => Builtin::ArduPilotHeli.load(),
        Some(p) => Library::load(p),
    }
}

/// Directory of cached tables: `$MA_TABLE_CACHE`, else the user's cache directory
/// (`$XDG_CACHE_HOME/ma-guidance/tables`, `~/.cache/ma-guidance/tables` on Linux), else
/// `.ma-guidance-tables` in the working directory.
pub fn cache_dir() -> PathBuf {
    std::env::var_os("MA_TABLE_CACHE")
        .map(PathBuf::from)
        .or_else(|| dirs::cache_dir().map(|d| d.join("ma-guidance").join("tables")))
        .unwrap_or_else(|| PathBuf::from(".ma-guidance-tables"))
}

/// The default grid for a library.
pub fn default_grid(lib: &Library, radius_m: f64) -> GridSpec {
    GridSpec::new(
        DEFAULT_DMAX_M,
        DEFAULT_DD_M,
        DEFAULT_BEARINGS,
        lib.trims.len(),
        radius_m,
        lib.max_speed_m_s(),
    )
}

/// Where the cached table for these inputs lives.
pub fn cached_table_path(
    lib: &Library,
    grid: &GridSpec,
    policy: &PolicySpec,
    solver: &SolverSettings,
) -> PathBuf {
    cached_path(lib, grid, policy, solver, None)
}

/// [`cached_table_path`] for a table with a pass-through terminal cost (its values are
/// part of the key).
fn cached_path(
    lib: &Library,
    grid: &GridSpec,
    policy: &PolicySpec,
    solver: &SolverSettings,
    terminal: Option<&Terminal>,
) -> PathBuf {
    let key = serde_json::to_string(&(grid, policy, solver)).expect("settings serialize");
    let mut bytes = [&lib.content_hash()[..], key.as_bytes()].concat();
    let kind = match terminal {
        None => format!("{:?}", policy.kind),
        Some(t) => {
            bytes.extend(t.values_s.iter().flat_map(|v| v.to_le_bytes()));
            format!("{:?}-pass", policy.kind)
        }
    };
    let name = format!("{}-{kind}-{}.mat", lib.meta.name, fingerprint(&bytes)).to_lowercase();
    cache_dir().join(name)
}

/// Loads the cached table for these inputs, building and caching it if missing or
/// unreadable. `build` runs the solver.
pub fn load_or_build(
    lib: &Library,
    grid: GridSpec,
    policy: PolicySpec,
    solver: SolverSettings,
    build: impl FnOnce() -> anyhow::Result<CostTable>,
) -> anyhow::Result<(CostTable, PathBuf, bool)> {
    load_or_build_pass(lib, grid, policy, solver, None, build)
}

/// [`load_or_build`] for a table with a pass-through terminal cost (None: hover goal).
pub fn load_or_build_pass(
    lib: &Library,
    grid: GridSpec,
    policy: PolicySpec,
    solver: SolverSettings,
    terminal: Option<&Terminal>,
    build: impl FnOnce() -> anyhow::Result<CostTable>,
) -> anyhow::Result<(CostTable, PathBuf, bool)> {
    let path = cached_path(lib, &grid, &policy, &solver, terminal);
    if let Ok(t) = CostTable::load_for(&path, lib) {
        let h = &t.header;
        if h.grid == grid
            && h.policy == policy
            && h.solver == solver
            && h.terminal.as_ref() == terminal
        {
            return Ok((t, path, false));
        }
    }
    let table = build()?;
    std::fs::create_dir_all(cache_dir())?;
    table.save(&path)?;
    Ok((table, path, true))
}

/// [`load_or_build`] with the value-iteration solver as the build step: the cached table
/// for these inputs, built (after `on_build`, e.g. a "building..." message) if missing.
pub fn load_or_solve(
    lib: &Library,
    grid: GridSpec,
    policy: PolicySpec,
    solver: SolverSettings,
    on_build: impl FnOnce(),
) -> anyhow::Result<CostTable> {
    let (table, _, _) = load_or_build(lib, grid, policy, solver, || {
        on_build();
        Ok(crate::bellman::solve(lib, grid, policy, solver, &mut |_, _| {})?.0)
    })?;
    Ok(table)
}

/// 64-bit FNV-1a as hex: a short, stable cache-file key (not a security hash; the table
/// header's SHA-256 library hash is what guards against a wrong table).
pub fn fingerprint(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}
