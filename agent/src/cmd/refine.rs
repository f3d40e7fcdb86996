//! `ma-agent refine`: a library refined by the flights that flew it
//! (`automaton::refine`, read back by `agent::flown`).

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct RefineArgs {
    /// The library the flights were flown with (as `fly --library`).
    #[arg(long)]
    pub library: cost_tables::defaults::LibraryArg,
    /// Where to write the refined library (a `.md` report is written beside it).
    #[arg(long, value_name = "LIB.toml")]
    pub out: PathBuf,
    /// Flight records: `fly --record` directories, their `flight.csv`, directories
    /// holding such directories (`tests/bench_ardupilot.py`'s work directory), or runs
    /// files (`--runs-out`).
    #[arg(required = true, value_name = "RECORD")]
    pub records: Vec<PathBuf>,
    /// One JSON object on stdout: `library`, `out`, `records`, `runs`, `cut_short`,
    /// `refined`, `kept`, `prior_eps_m`, `mean_shift_m`.
    #[arg(long)]
    pub json: bool,
    /// Also write the runs used, one a line with the record each came from
    /// (`maneuver_id,dx_m,dy_m,record`, exact): a RECORD for a later `refine`.
    #[arg(long, value_name = "RUNS.csv")]
    pub runs_out: Option<PathBuf>,
    /// The refined library's name (default: the library's, with `-flown`).
    #[arg(long)]
    pub name: Option<String>,
}

/// Every `flight.csv` a RECORD names, sorted, each once.
fn flight_files(records: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for r in records {
        if r.is_file() {
            files.push(r.clone());
        } else if r.join("flight.csv").is_file() {
            files.push(r.join("flight.csv"));
        } else if r.is_dir() {
            let entries =
                std::fs::read_dir(r).with_context(|| format!("reading {}", r.display()))?;
            let before = files.len();
            for e in entries {
                let csv = e?.path().join("flight.csv");
                if csv.is_file() {
                    files.push(csv);
                }
            }
            if files.len() == before {
                bail!(
                    "{}: no flight.csv in it nor in its directories",
                    r.display()
                );
            }
        } else {
            bail!("{}: no such file or directory", r.display());
        }
    }
    files.sort();
    files.dedup();
    Ok(files)
}

pub fn run(args: RefineArgs) -> Result<()> {
    if let cost_tables::defaults::LibraryArg::File(p) = &args.library {
        let same = |a: &Path, b: &Path| {
            a.canonicalize()
                .ok()
                .is_some_and(|a| b.canonicalize().ok() == Some(a))
        };
        if same(p, &args.out) {
            bail!(
                "--out {} is the library refined: write the refined one to another file",
                args.out.display()
            );
        }
    }
    let lib = args.library.load()?;
    let files = flight_files(&args.records)?;
    let (mut sources, mut cut) = (Vec::new(), 0);
    for f in &files {
        let (r, c) = agent::flown::runs_in(f, &lib)?;
        let from = f.display().to_string();
        sources.extend(r.into_iter().map(|run| (run, from.clone())));
        cut += c;
    }
    let runs: Vec<_> = sources.iter().map(|&(run, _)| run).collect();
    if runs.is_empty() {
        bail!(
            "no maneuver ran to its end in {} record file(s): nothing to refine {} by",
            files.len(),
            lib.meta.name
        );
    }
    if let Some(p) = &args.runs_out {
        std::fs::write(p, agent::flown::runs_file(&sources))
            .with_context(|| format!("writing {}", p.display()))?;
    }
    let note = format!(
        "ma-agent refine --library {} ({} files, {} maneuver runs)",
        args.library,
        files.len(),
        runs.len()
    );
    let (mut out, what) = automaton::refine::refine(&lib, &runs, &note, &args.out)?;
    if let Some(name) = &args.name {
        out.meta.name.clone_from(name);
    }
    write(&out, &args.out)?;
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "library": lib.meta.name, "out": args.out, "records": files.len(),
                "runs": what.runs, "cut_short": cut, "refined": what.refined, "kept": what.kept,
                "prior_eps_m": [what.prior_eps_m.0, what.prior_eps_m.1],
                "mean_shift_m": what.mean_shift_m,
            })
        );
    } else {
        println!(
            "{}: {} maneuvers refined from {} runs in {} files ({} cut short, left out); {} kept (fewer than {} runs), given eps ({:.3}, {:.3}) m; refined endpoints moved {:.2} m on average",
            args.out.display(),
            what.refined,
            what.runs,
            files.len(),
            cut,
            what.kept,
            automaton::refine::MIN_FLOWN_RUNS,
            what.prior_eps_m.0,
            what.prior_eps_m.1,
            what.mean_shift_m
        );
    }
    Ok(())
}

/// LIB.toml and its report LIB.md.
fn write(lib: &automaton::Library, path: &Path) -> Result<()> {
    std::fs::write(path, lib.to_toml()).with_context(|| format!("writing {}", path.display()))?;
    let md = path.with_extension("md");
    let report = format!(
        "# {}\n\n{}\n\n{}",
        lib.meta.name,
        lib.meta
            .extra
            .get("refined")
            .and_then(|v| v.as_str())
            .unwrap_or_default(),
        lib.markdown_tables()
    );
    std::fs::write(&md, report).with_context(|| format!("writing {}", md.display()))
}
