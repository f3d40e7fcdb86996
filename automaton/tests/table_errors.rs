//! Table files: round trip, and every loading error is refused with a clear message.
use std::path::Path;

use automaton::grid::GridSpec;
use automaton::table::{hex, Convergence, CostTable, TableHeader, FORMAT_VERSION};
use automaton::{Library, PolicySpec, SolverSettings};

fn samples() -> Library {
    Library::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/paper-samples.toml"
    ))
    .unwrap()
}

fn table(lib: &Library) -> CostTable {
    let grid = GridSpec::new(2.0, 0.5, 8, lib.trims.len(), 0.5, 3.0);
    let values = (0..grid.len()).map(|i| i as f32 * 0.5).collect();
    let header = TableHeader {
        library_name: lib.meta.name.clone(),
        library_hash: hex(&lib.content_hash()),
        trim_ids: lib.trims.iter().map(|t| t.id).collect(),
        grid,
        policy: PolicySpec::robust(),
        solver: SolverSettings::default(),
        convergence: Convergence {
            sweeps: 3,
            residual_s: 1e-4,
            converged: true,
            unreachable_nodes: 0,
        },
        terminal: None,
    };
    let actions = (0..grid.len() as u32).collect();
    CostTable {
        header,
        values,
        actions,
    }
}

fn refuse(bytes: &[u8], needle: &str) {
    let e = CostTable::from_bytes(bytes, Path::new("t.mat"))
        .expect_err("must be refused")
        .to_string();
    assert!(
        e.starts_with("t.mat") && e.contains(needle),
        "`{needle}` missing in: {e}"
    );
}

#[test]
fn round_trip_is_exact() {
    let lib = samples();
    let t = table(&lib);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.mat");
    t.save(&p).unwrap();
    let back = CostTable::load_for(&p, &lib).unwrap();
    assert_eq!(back.header, t.header);
    assert_eq!(back.values, t.values);
    assert_eq!(back.actions, t.actions);
    assert_eq!(back.to_bytes(), t.to_bytes());
}

/// Writers racing for one cache file (two agents starting on a cold cache, or parallel
/// tests) all succeed, and the file left is a complete table: with a shared temporary
/// name, the second rename failed with "No such file or directory".
#[test]
fn concurrent_saves_of_one_table_all_succeed() {
    let lib = samples();
    let t = table(&lib);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.mat");
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..8)
            .map(|_| s.spawn(|| (0..20).try_for_each(|_| t.save(&p))))
            .collect();
        for h in handles {
            h.join().unwrap().expect("every save succeeds");
        }
    });
    assert_eq!(
        CostTable::load_for(&p, &lib).unwrap().to_bytes(),
        t.to_bytes()
    );
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "no temporary file left behind");
}

/// The header's floats come back bit for bit, also those with no short decimal form (the
/// full-envelope library's extension speed, 10.000000199999999 m/s): the table cache compares headers,
/// and a last-bit difference rebuilt the default table on every flight.
#[test]
fn header_floats_round_trip_to_the_bit() {
    let lib = samples();
    let mut t = table(&lib);
    for v in [
        9.999,
        // the full-envelope library's extension speed, hypot(u, v) of its fastest trim
        10.000_000_199_999_999,
        0.1 + 0.2,
        std::f64::consts::PI,
        1.0 / 3.0,
        2.999_999_999_999_999_6,
    ] {
        t.header.grid.v_ext_m_s = v;
        t.header.grid.radius_m = v / 7.0;
        let back = CostTable::from_bytes(&t.to_bytes(), Path::new("t.mat")).unwrap();
        assert_eq!(back.header.grid, t.header.grid, "{v}");
    }
}

#[test]
fn wrong_magic() {
    let mut b = table(&samples()).to_bytes();
    b[0] = b'X';
    refuse(&b, "bad magic");
}

#[test]
fn wrong_version() {
    let mut b = table(&samples()).to_bytes();
    b[8..12].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    refuse(
        &b,
        &format!("format version {} is not supported", FORMAT_VERSION + 1),
    );
    // A version-1 table (lookups blended across the target radius) is refused too.
    b[8..12].copy_from_slice(&1u32.to_le_bytes());
    refuse(&b, "format version 1 is not supported");
}

#[test]
fn truncated_anywhere() {
    let b = table(&samples()).to_bytes();
    for cut in [0, 5, 11, 30, b.len() / 2, b.len() - 1] {
        refuse(&b[..cut], "truncated");
    }
}

#[test]
fn checksum_mismatch() {
    let mut b = table(&samples()).to_bytes();
    let n = b.len();
    b[n - 100] ^= 0x40; // a value byte
    refuse(&b, "checksum mismatch");
}

#[test]
fn trailing_bytes() {
    let mut b = table(&samples()).to_bytes();
    b.push(0);
    refuse(&b, "unexpected bytes after the checksum");
}

#[test]
fn table_from_another_library() {
    let lib = samples();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.mat");
    table(&lib).save(&p).unwrap();
    let mut other = lib.clone();
    other.trims[0].eps_u += 0.01;
    let e = CostTable::load_for(&p, &other).unwrap_err().to_string();
    assert!(
        e.contains("built from library") && e.contains("rebuild"),
        "{e}"
    );
}

#[test]
fn missing_file() {
    let e = CostTable::load(Path::new("/nonexistent/t.mat"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/t.mat"), "{e}");
}

/// A table whose stored node action names a maneuver its trim does not have is refused
/// by the policy (with the node), not followed; one without actions is searched.
#[test]
fn stored_actions_out_of_range_are_refused() {
    let lib = samples();
    let mut t = table(&lib);
    t.actions.fill(automaton::table::NO_ACTION);
    let i = t.header.grid.slab() + 3; // trim 1
    t.actions[i] = automaton::table::NodeAction {
        coast_sample: None,
        maneuver_pos: 63,
    }
    .pack();
    let e = automaton::Policy::new(t.clone(), &lib, 0.05)
        .expect_err("must be refused")
        .to_string();
    assert!(
        e.contains(&format!("node {i}")) && e.contains("stored action"),
        "{e}"
    );
    t.actions[i] = automaton::table::NO_ACTION;
    let p = automaton::Policy::new(t, &lib, 0.05).unwrap();
    let d = p.decide(1.5, 0.3, 1);
    assert_eq!(
        d.best.action(1),
        p.decide_search(1.5, 0.3, 1).best.action(1)
    );
}
