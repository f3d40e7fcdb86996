//! The cost-table file: a versioned, checksummed binary holding the time-to-go J(d, b, q).
//!
//! Layout (all integers little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `MATABLE\0` |
//! | 4 | format version (u32) |
//! | 4 | header length H (u32) |
//! | H | header, JSON (`TableHeader`: grid, policy and weights, solver settings, library hash) |
//! | 8 | number of values N (u64), equal to the grid's node count |
//! | 4 N | values, f32, index (q, k, m) -> (q n_d + k) n_b + m; +inf = unreachable |
//! | 4 N | each node's best action, u32, same index (see [`NodeAction`]) |
//! | 32 | SHA-256 of every byte before it |
//!
//! The header holds nothing that depends on the machine or the run (no wall time, no
//! thread count), so the same inputs give the same bytes.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::grid::{GridSpec, BIG_S, UNREACHABLE_ABOVE};
use crate::library::Library;
use crate::perturbation::PolicySpec;

pub const MAGIC: &[u8; 8] = b"MATABLE\0";
/// Format version. 2: the same layout as 1, but lookups into stationary trims no longer
/// blend across the target radius (`GridSpec::stencil_xy_same_side`), so a version-1 table
/// holds different values for the same inputs and is refused (rebuild it). 3: each node's
/// best action follows the values (the policy's candidates, issue 12).
pub const FORMAT_VERSION: u32 = 3;

/// A node's best action as the solver found it, packed in a u32: the maneuver's position in
/// its trim's outgoing list (`Model::outgoing`) in the low 8 bits, the coast sample index
/// plus one above (0: start the maneuver now; samples are `Model::coast_taus`).
/// `u32::MAX`: none (a goal node, or one the solver never reached).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NodeAction {
    /// Index into the trim's coasting durations; None: start the maneuver now.
    pub coast_sample: Option<usize>,
    /// Position in the trim's outgoing maneuvers.
    pub maneuver_pos: usize,
}

/// The packed "no action".
pub const NO_ACTION: u32 = u32::MAX;

impl NodeAction {
    /// The packed form stored in the table.
    pub fn pack(self) -> u32 {
        (self.coast_sample.map_or(0, |t| t as u32 + 1) << 8) | self.maneuver_pos as u32
    }

    /// From the packed form; None for [`NO_ACTION`].
    #[inline]
    pub fn unpack(a: u32) -> Option<NodeAction> {
        (a != NO_ACTION).then(|| NodeAction {
            coast_sample: (a >> 8).checked_sub(1).map(|t| t as usize),
            maneuver_pos: (a & 0xff) as usize,
        })
    }
}

/// Solver settings recorded with the table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolverSettings {
    /// Convergence: stop when max |J_new - J_old| over reachable nodes is below this, s.
    pub tolerance_s: f64,
    pub max_sweeps: u32,
    /// Coasting samples: step chosen so that one step moves at most this many grid
    /// cells (distance step or bearing step).
    pub coast_cells_per_step: f64,
    /// Upper bound on the coasting duration considered, s.
    pub max_coast_s: f64,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            tolerance_s: 1e-3,
            max_sweeps: 400,
            coast_cells_per_step: 2.0,
            max_coast_s: 40.0,
        }
    }
}

/// Outcome of the value iteration, recorded with the table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Convergence {
    pub sweeps: u32,
    pub residual_s: f64,
    pub converged: bool,
    /// Nodes still unreachable at the end (should be 0 for a complete library).
    pub unreachable_nodes: u64,
}

/// A pass-through goal (issue 11): the leg ends on entering the target circle in any
/// trim, and what follows is valued by the terminal cost: per trim and grid bearing, the
/// time to go from entering the circle with the waypoint at that relative bearing (the
/// next leg's value, `cost-tables`' `passthrough` module). Without it a table's goal is
/// hover inside the circle, at no cost.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Terminal {
    /// Trim-major: `values_s[q * n_bearing + m]`, s, finite.
    pub values_s: Vec<f32>,
    /// Where it comes from, for people and cache keys: the next waypoint's distance from
    /// this one, m, and the turn from this leg's direction to the next's, rad (clockwise).
    pub next_distance_m: f64,
    pub turn_rad: f64,
}

impl Terminal {
    /// The terminal cost in trim q with the waypoint at body coordinates (gx, gy),
    /// interpolated linearly in bearing (periodic).
    #[inline]
    pub fn at(&self, grid: &crate::grid::GridSpec, q: usize, gx: f32, gy: f32) -> f32 {
        let nb = grid.n_bearing;
        let row = &self.values_s[q * nb..(q + 1) * nb];
        let b = crate::frame::fast_atan2(gy, gx);
        let f = ((b + std::f32::consts::PI) / grid.bearing_step_rad() as f32).rem_euclid(nb as f32);
        let m0 = (f as usize).min(nb - 1);
        let w = f - m0 as f32;
        row[m0] * (1.0 - w) + row[(m0 + 1) % nb] * w
    }

    /// Smallest value over every trim and bearing of trim q.
    pub fn min_s(&self, n_bearing: usize, q: usize) -> f32 {
        self.values_s[q * n_bearing..(q + 1) * n_bearing]
            .iter()
            .copied()
            .fold(f32::INFINITY, f32::min)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TableHeader {
    pub library_name: String,
    /// Hex SHA-256 of the library content (`Library::content_hash`).
    pub library_hash: String,
    /// Trim ids in table order (the outer dimension).
    pub trim_ids: Vec<u32>,
    pub grid: GridSpec,
    pub policy: PolicySpec,
    pub solver: SolverSettings,
    pub convergence: Convergence,
    /// Pass-through goal; None: hover inside the target radius (tables before it had none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub terminal: Option<Terminal>,
}

#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error("{file}: cannot read")]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: not a cost table (bad magic bytes)")]
    BadMagic { file: PathBuf },
    #[error("{file}: table format version {found} is not supported (this build reads version {FORMAT_VERSION}); rebuild the table")]
    Version { file: PathBuf, found: u32 },
    #[error("{file}: truncated: {what} needs {need} bytes, only {have} left")]
    Truncated {
        file: PathBuf,
        what: &'static str,
        need: u64,
        have: u64,
    },
    #[error("{file}: checksum mismatch: the file is corrupt")]
    Checksum { file: PathBuf },
    #[error("{file}: bad header: {message}")]
    Header { file: PathBuf, message: String },
    #[error("{file}: {trailing} unexpected bytes after the checksum")]
    Trailing { file: PathBuf, trailing: u64 },
    #[error("{file}: built from library `{table_name}` ({table_hash}), not from the given library `{lib_name}` ({lib_hash}); rebuild the table with this library")]
    LibraryMismatch {
        file: PathBuf,
        table_name: String,
        table_hash: String,
        lib_name: String,
        lib_hash: String,
    },
}

/// A cost table in memory. Unreachable values are held as `BIG_S` (finite, so
/// interpolation never yields NaN) and written as +inf.
#[derive(Clone, Debug)]
pub struct CostTable {
    pub header: TableHeader,
    pub values: Vec<f32>,
    /// Per node, its best action packed ([`NodeAction`]), same index as `values`.
    pub actions: Vec<u32>,
}

pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

impl CostTable {
    /// One trim's slab of values.
    pub fn slab(&self, q: usize) -> &[f32] {
        let n = self.header.grid.slab();
        &self.values[q * n..(q + 1) * n]
    }

    /// Serializes to the file layout.
    pub fn to_bytes(&self) -> Vec<u8> {
        let header = serde_json::to_vec(&self.header).expect("header serializes");
        let mut out = Vec::with_capacity(8 + 8 + header.len() + 8 + 8 * self.values.len() + 32);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(header.len() as u32).to_le_bytes());
        out.extend_from_slice(&header);
        out.extend_from_slice(&(self.values.len() as u64).to_le_bytes());
        for &v in &self.values {
            let v = if v > UNREACHABLE_ABOVE {
                f32::INFINITY
            } else {
                v
            };
            out.extend_from_slice(&v.to_le_bytes());
        }
        // One action per node; a table made without them stores "none".
        for i in 0..self.values.len() {
            let a = self.actions.get(i).copied().unwrap_or(NO_ACTION);
            out.extend_from_slice(&a.to_le_bytes());
        }
        let sum = Sha256::digest(&out);
        out.extend_from_slice(&sum);
        out
    }

    /// Writes atomically: a temporary file of this writer's own (process id and a
    /// per-process counter), then a rename over `path`. Writers racing for the same path
    /// (two agents starting on a cold cache) each rename a complete file, and the last
    /// one wins; with a shared temporary name the second rename found it gone.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        static WRITER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let n = WRITER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(format!(".{}-{n}.tmp", std::process::id()));
        let tmp = std::path::PathBuf::from(tmp);
        if let Err(e) = std::fs::write(&tmp, self.to_bytes()) {
            let _ = std::fs::remove_file(&tmp);
            return Err(e);
        }
        std::fs::rename(&tmp, path).inspect_err(|_| {
            let _ = std::fs::remove_file(&tmp);
        })
    }

    pub fn load(path: &Path) -> Result<CostTable, TableError> {
        let bytes = std::fs::read(path).map_err(|source| TableError::Io {
            file: path.to_owned(),
            source,
        })?;
        CostTable::from_bytes(&bytes, path)
    }

    /// Loads and checks that the table was built from `lib`.
    pub fn load_for(path: &Path, lib: &Library) -> Result<CostTable, TableError> {
        let t = CostTable::load(path)?;
        t.check_library(lib, path)?;
        Ok(t)
    }

    pub fn check_library(&self, lib: &Library, file: &Path) -> Result<(), TableError> {
        let lib_hash = hex(&lib.content_hash());
        if lib_hash != self.header.library_hash {
            return Err(TableError::LibraryMismatch {
                file: file.to_owned(),
                table_name: self.header.library_name.clone(),
                table_hash: self.header.library_hash[..12.min(self.header.library_hash.len())]
                    .to_owned(),
                lib_name: lib.meta.name.clone(),
                lib_hash: lib_hash[..12].to_owned(),
            });
        }
        Ok(())
    }

    pub fn from_bytes(bytes: &[u8], file: &Path) -> Result<CostTable, TableError> {
        let f = || file.to_owned();
        let mut r = Reader {
            bytes,
            pos: 0,
            file,
        };
        if r.take(8, "magic")? != MAGIC {
            return Err(TableError::BadMagic { file: f() });
        }
        let version = u32::from_le_bytes(r.take(4, "format version")?.try_into().unwrap());
        if version != FORMAT_VERSION {
            return Err(TableError::Version {
                file: f(),
                found: version,
            });
        }
        let hlen = u32::from_le_bytes(r.take(4, "header length")?.try_into().unwrap()) as usize;
        let header_bytes = r.take(hlen, "header")?;
        let n = u64::from_le_bytes(r.take(8, "value count")?.try_into().unwrap());
        let need = n.checked_mul(4).ok_or_else(|| TableError::Header {
            file: f(),
            message: format!("value count {n} overflows"),
        })?;
        let raw = r.take(usize::try_from(need).unwrap_or(usize::MAX), "values")?;
        let raw_actions = r.take(raw.len(), "actions")?;
        let body_end = r.pos;
        let sum = r.take(32, "checksum")?;
        if r.pos != bytes.len() {
            return Err(TableError::Trailing {
                file: f(),
                trailing: (bytes.len() - r.pos) as u64,
            });
        }
        if Sha256::digest(&bytes[..body_end]).as_slice() != sum {
            return Err(TableError::Checksum { file: f() });
        }
        let header: TableHeader =
            serde_json::from_slice(header_bytes).map_err(|e| TableError::Header {
                file: f(),
                message: e.to_string(),
            })?;
        let g = &header.grid;
        if g.n_d < 2
            || g.n_bearing < 4
            || g.n_trims != header.trim_ids.len()
            || !(g.dd_m > 0.0)
            || !(g.v_ext_m_s > 0.0)
        {
            return Err(TableError::Header {
                file: f(),
                message: format!("inconsistent grid {g:?}"),
            });
        }
        if g.len() as u64 != n {
            return Err(TableError::Header {
                file: f(),
                message: format!("{n} values for a grid of {} nodes", g.len()),
            });
        }
        let values = raw
            .chunks_exact(4)
            .map(|c| {
                let v = f32::from_le_bytes(c.try_into().unwrap());
                if v.is_finite() {
                    v
                } else {
                    BIG_S
                }
            })
            .collect();
        let actions = raw_actions
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        Ok(CostTable {
            header,
            values,
            actions,
        })
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
    file: &'a Path,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], TableError> {
        let have = self.bytes.len() - self.pos;
        if n > have {
            return Err(TableError::Truncated {
                file: self.file.to_owned(),
                what,
                need: n as u64,
                have: have as u64,
            });
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
}
