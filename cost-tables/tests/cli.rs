//! The `cost-tables` command line as users script it: JSON keys, exit codes, errors.
use std::path::Path;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cost-tables"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("runs")
}

const SMALL: [&str; 6] = ["--dmax", "30", "--dd", "0.5", "--bearings", "36"];

fn build(dir: &Path, policy: &str) -> String {
    let out = dir.join(format!("{policy}.mat"));
    let out_s = out.to_str().unwrap().to_owned();
    let mut args = vec!["build", "--policy", policy, "--json", "--out", &out_s];
    args.extend(SMALL);
    let o = run(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in ["states", "sweeps", "residual", "wall_s", "backups_per_s"] {
        assert!(v[k].is_number(), "build --json lacks `{k}`: {v}");
    }
    assert_eq!(v["states"], 61 * 36 * 20);
    out_s
}

#[test]
fn build_plan_inspect_round() {
    let dir = tempfile::tempdir().unwrap();
    let table = build(dir.path(), "robust");
    let svg = dir.path().join("plan.svg");
    let o = run(&[
        "plan",
        "--table",
        &table,
        "--start",
        "0,0,0,4",
        "--goal",
        "5.1,24.9",
        "--radius",
        "0.5",
        "--json",
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["reached"], true);
    assert!(v["final_error_m"].as_f64().unwrap() <= 0.5);
    assert_eq!(v["final"]["trim"], 1);
    for k in ["north_m", "east_m", "heading_deg"] {
        assert!(v["final"][k].is_number());
    }
    let actions = v["actions"].as_array().unwrap();
    let total: f64 = actions
        .iter()
        .map(|a| a["duration_s"].as_f64().unwrap())
        .sum();
    assert!((total - v["predicted_time_s"].as_f64().unwrap()).abs() < 1e-6);
    assert!(v["table_time_s"].as_f64().unwrap() > 5.0);
    for a in actions {
        match a["kind"].as_str().unwrap() {
            "coast" => assert!(a["trim"].is_u64()),
            "maneuver" => assert!(a["maneuver"].is_u64()),
            k => panic!("unknown kind {k}"),
        }
    }
    let svg_text = std::fs::read_to_string(&svg).unwrap();
    // Plotters draws each dash of a maneuver as its own segment: many more segments than
    // actions, and the legend names the policy and its time.
    assert!(
        svg_text.starts_with("<svg") && svg_text.contains("robust ("),
        "legend missing"
    );
    let segments = svg_text.matches("<line").count() + svg_text.matches("<polyline").count();
    assert!(
        segments > 3 * actions.len(),
        "{segments} segments for {} actions",
        actions.len()
    );

    let heat = dir.path().join("heat.svg");
    let o = run(&["inspect", &table, "--svg", heat.to_str().unwrap()]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("Robust") && text.contains("converged true"),
        "{text}"
    );
    assert!(std::fs::metadata(&heat).unwrap().len() > 10_000);
}

#[test]
fn errors_are_clear_and_nonzero() {
    let dir = tempfile::tempdir().unwrap();
    let table = build(dir.path(), "nominal");
    let cases: &[(&[&str], &str)] = &[
        (
            &[
                "plan", "--table", &table, "--start", "0,0,0", "--goal", "1,1",
            ],
            "--start `0,0,0`: expected 4",
        ),
        (
            &[
                "plan", "--table", &table, "--start", "0,0,0,99", "--goal", "1,1",
            ],
            "trim 99 is not in library",
        ),
        (
            &[
                "plan", "--table", &table, "--start", "0,0,0,4", "--goal", "1,x",
            ],
            "--goal `1,x`",
        ),
        (
            &[
                "plan",
                "--table",
                "/nonexistent.mat",
                "--start",
                "0,0,0,4",
                "--goal",
                "1,1",
            ],
            "/nonexistent.mat",
        ),
        (
            &[
                "build",
                "--library",
                "/nonexistent.toml",
                "--out",
                "/tmp/x.mat",
            ],
            "/nonexistent.toml",
        ),
        (
            &["build", "--library", "envelop", "--out", "/tmp/x.mat"],
            "`envelop` is neither a built-in library (paper, envelope, ardupilot-heli) nor a library file",
        ),
        (&["build", "--dd", "0", "--out", "/tmp/x.mat"], "--dd 0"),
        (
            &[
                "build",
                "--alpha-trim",
                "0.5,0.5,0.5",
                "--out",
                "/tmp/x.mat",
            ],
            "sum to 1",
        ),
        (
            &[
                "plan",
                "--table",
                &table,
                "--library",
                concat!(
                    env!("CARGO_MANIFEST_DIR"),
                    "/../automaton/tests/fixtures/paper-samples.toml"
                ),
                "--start",
                "0,0,0,4",
                "--goal",
                "1,1",
            ],
            "built from library",
        ),
    ];
    for (args, needle) in cases {
        let o = run(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} should fail");
        assert!(err.contains(needle), "{args:?}: `{needle}` not in: {err}");
    }
    // A corrupted table is refused.
    let mut bytes = std::fs::read(&table).unwrap();
    let n = bytes.len();
    bytes[n - 64] ^= 1;
    let bad = dir.path().join("bad.mat");
    std::fs::write(&bad, bytes).unwrap();
    let o = run(&["inspect", bad.to_str().unwrap()]);
    assert!(
        !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("checksum mismatch")
    );
}

/// The provisional library stays committed as the no-simulator baseline.
const PROVISIONAL_LIBRARY: &str = "cost-tables/library/xcell-provisional.toml";

#[test]
fn committed_provisional_library_is_what_the_generator_writes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lib.toml");
    let o = run(&["library", "--out", out.to_str().unwrap()]);
    assert!(o.status.success());
    let path = cost_tables::defaults::repo_root().join(PROVISIONAL_LIBRARY);
    let committed = std::fs::read_to_string(&path).unwrap();
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        committed,
        "regenerate with `cost-tables library --out {PROVISIONAL_LIBRARY}`"
    );
}

#[test]
fn same_inputs_same_bytes() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    assert_eq!(
        std::fs::read(build(a.path(), "robust")).unwrap(),
        std::fs::read(build(b.path(), "robust")).unwrap()
    );
}
