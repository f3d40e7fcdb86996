//! The default library, grid and policies (the tables built from them are cached by
//! [`crate::cache`]).

use std::path::{Path, PathBuf};

use automaton::{GridSpec, Library};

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
    /// The course catalogue (with course steps) characterized on ArduPilot's trad-heli
    /// SITL over MAVLink (`ardupilot-heli-characterized.toml`, `ma-agent characterize
    /// --connect`), refined by 144 flights of it (`ardupilot-heli.toml`, `ma-agent refine`).
    ArduPilotHeli,
}

impl Builtin {
    pub const ALL: [Builtin; 3] = [Builtin::Paper, Builtin::Envelope, Builtin::ArduPilotHeli];

    /// The built-in library of this name.
    pub fn by_name(name: &str) -> Option<Builtin> {
        Builtin::ALL.into_iter().find(|b| b.name() == name)
    }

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

/// A `--library` argument: a built-in library by name ([`Builtin::by_name`]), else a
/// library file that exists. Parsed when the command line is, so that a typo is refused
/// with the names it could have meant before anything starts.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LibraryArg {
    Builtin(Builtin),
    File(PathBuf),
}

impl std::str::FromStr for LibraryArg {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if let Some(b) = Builtin::by_name(s) {
            return Ok(LibraryArg::Builtin(b));
        }
        let p = PathBuf::from(s);
        if p.is_file() {
            return Ok(LibraryArg::File(p));
        }
        let names: Vec<&str> = Builtin::ALL.iter().map(|b| b.name()).collect();
        Err(format!(
            "`{s}` is neither a built-in library ({}) nor a library file",
            names.join(", ")
        ))
    }
}

impl std::fmt::Display for LibraryArg {
    /// As it was given: the built-in name or the file's path.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LibraryArg::Builtin(b) => f.write_str(b.name()),
            LibraryArg::File(p) => write!(f, "{}", p.display()),
        }
    }
}

impl LibraryArg {
    pub fn load(&self) -> Result<Library, automaton::library::LibraryError> {
        match self {
            LibraryArg::Builtin(b) => b.load(),
            LibraryArg::File(p) => Library::load(p),
        }
    }
}

/// The library a command line names; none: `default`.
pub fn load_library(
    arg: Option<&LibraryArg>,
    default: Builtin,
) -> Result<Library, automaton::library::LibraryError> {
    match arg {
        None => default.load(),
        Some(a) => a.load(),
    }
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
