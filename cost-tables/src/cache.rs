//! The on-disk cache of tables ("build on first use": a table is built the first time it
//! is needed and reused while the library and the settings are unchanged), keyed by
//! content: the library's hash, the grid, the policy, the solver settings and, for a
//! pass-through table, its terminal cost. Several processes may share it: a table is
//! written to a temporary file and renamed into place, verified (checksum, library) on
//! every load, and built by one process at a time (an advisory lock beside it); the
//! others wait and load it.

use std::path::{Path, PathBuf};

use anyhow::Context;
use automaton::table::Terminal;
use automaton::{CostTable, GridSpec, Library, PolicySpec, SolverSettings};

/// Directory of cached tables: `$MA_TABLE_CACHE`, else the user's cache directory
/// (`$XDG_CACHE_HOME/ma-guidance/tables`, `~/.cache/ma-guidance/tables` on Linux), else
/// `.ma-guidance-tables` in the working directory.
pub fn cache_dir() -> PathBuf {
    std::env::var_os("MA_TABLE_CACHE")
        .map(PathBuf::from)
        .or_else(|| dirs::cache_dir().map(|d| d.join("ma-guidance").join("tables")))
        .unwrap_or_else(|| PathBuf::from(".ma-guidance-tables"))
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
    let cached = || {
        CostTable::load_for(&path, lib).ok().filter(|t| {
            let h = &t.header;
            h.grid == grid
                && h.policy == policy
                && h.solver == solver
                && h.terminal.as_ref() == terminal
        })
    };
    if let Some(t) = cached() {
        return Ok((t, path, false));
    }
    // One builder per table: another process building it holds the lock; when it lets go
    // the table is there (written to a temporary file, then renamed: never read torn).
    let dir = cache_dir();
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("creating the table cache {}", dir.display()))?;
    let lock = lock_path(&path);
    let lock_file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&lock)
        .with_context(|| format!("opening {}", lock.display()))?;
    if let Err(std::fs::TryLockError::WouldBlock) = lock_file.try_lock() {
        eprintln!(
            "cost-tables: {} is being built by another process or thread; waiting for it",
            path.display()
        );
        lock_file
            .lock()
            .with_context(|| format!("locking {}", lock.display()))?;
    }
    if let Some(t) = cached() {
        return Ok((t, path, false));
    }
    let table = build()?;
    table
        .save(&path)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok((table, path, true))
}

/// The lock file beside a cached table (kept: removing it could let a second builder in
/// on a fresh inode while the first still holds the old one).
fn lock_path(table: &Path) -> PathBuf {
    let mut p = table.as_os_str().to_owned();
    p.push(".lock");
    PathBuf::from(p)
}

/// One table in the cache.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Entry {
    pub path: PathBuf,
    pub bytes: u64,
    /// The library name and the table's kind, from the header (None: not a readable
    /// table, e.g. corrupt or of another format version).
    pub library: Option<String>,
    /// `nominal`, `robust`, `nominal-pass` or `robust-pass`.
    pub kind: Option<String>,
    /// Seconds since the Unix epoch.
    pub modified_s: u64,
}

/// The tables in the cache directory, by name.
pub fn entries() -> std::io::Result<Vec<Entry>> {
    let dir = cache_dir();
    let read = match std::fs::read_dir(&dir) {
        Ok(r) => r,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e),
    };
    let mut out = Vec::new();
    for e in read {
        let e = e?;
        let path = e.path();
        if path.extension().is_none_or(|x| x != "mat") {
            continue;
        }
        let meta = e.metadata()?;
        let header = CostTable::load(&path).ok().map(|t| t.header);
        out.push(Entry {
            bytes: meta.len(),
            library: header.as_ref().map(|h| h.library_name.clone()),
            kind: header.as_ref().map(|h| {
                let kind = format!("{:?}", h.policy.kind).to_lowercase();
                if h.terminal.is_some() {
                    format!("{kind}-pass")
                } else {
                    kind
                }
            }),
            modified_s: meta
                .modified()
                .ok()
                .and_then(|m| m.duration_since(std::time::UNIX_EPOCH).ok())
                .map_or(0, |d| d.as_secs()),
            path,
        });
    }
    out.sort_by(|a, b| a.path.cmp(&b.path));
    Ok(out)
}

/// Removes every table of the cache (and the lock and temporary files beside them) that
/// no process is building now; returns (files removed, bytes freed).
pub fn clear() -> std::io::Result<(usize, u64)> {
    let dir = cache_dir();
    let read = match std::fs::read_dir(&dir) {
        Ok(r) => r,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((0, 0)),
        Err(e) => return Err(e),
    };
    let (mut n, mut bytes) = (0, 0);
    let mut tables = Vec::new();
    for e in read {
        let path = e?.path();
        if path.extension().is_some_and(|x| x == "mat") {
            tables.push(path);
        }
    }
    for table in tables {
        let lock = lock_path(&table);
        // A table being built stays, with its lock and temporary file.
        let guard = std::fs::OpenOptions::new().write(true).open(&lock).ok();
        if let Some(f) = &guard {
            if f.try_lock().is_err() {
                continue;
            }
        }
        let name = table.file_name().map(|n| n.to_owned()).unwrap_or_default();
        for e in std::fs::read_dir(&dir)? {
            let p = e?.path();
            let Some(pn) = p.file_name() else { continue };
            let is_tmp = pn.to_string_lossy().starts_with(&*name.to_string_lossy())
                && pn.to_string_lossy().ends_with(".tmp");
            if p == table || is_tmp {
                bytes += p.metadata().map_or(0, |m| m.len());
                std::fs::remove_file(&p)?;
                n += 1;
            }
        }
        if guard.is_some() {
            let _ = std::fs::remove_file(&lock);
        }
    }
    Ok((n, bytes))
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
