//! The maneuvers flights flew, read back from `fly --record` files (`flight.csv`), for
//! `ma-agent refine` (`automaton::refine`).
//!
//! A maneuver's rows carry the activity `Maneuver { maneuver_id: ID; until_s: T }`
//! (`record::activity_field`), from the row it was
//! decided at, whose time is its start, to its last control step before T. A maneuver
//! that ran to its end is followed by a row at T or later; one cut short (the waypoint
//! reached in hover, a capture, the end of the record) is not, and is left out. Its run
//! is the displacement from its first row to T (interpolated between the rows around T),
//! in the heading frame of its first row: the course heading before a course step, as the
//! library's rows are measured (`automaton::steady`).
//!
//! The runs can be kept as a runs file ([`RUNS_HEADER`]: one run a line, with the record
//! it came from), which `ma-agent refine` reads as it reads a record: the shipped
//! `ardupilot-heli` library is its characterization refined by such a file.

use crate::record::Record;
use anyhow::{bail, Context, Result};
use automaton::refine::FlownRun;
use automaton::Library;
use std::path::Path;

/// One row of a record: the columns a run needs.
#[derive(Clone, Debug, PartialEq)]
struct Row {
    t_s: f64,
    north_m: f64,
    east_m: f64,
    heading_rad: f64,
    activity: String,
}

/// The header of a runs file.
pub const RUNS_HEADER: &str = "maneuver_id,dx_m,dy_m,record";

/// The runs of every maneuver `lib` has that ran to its end in `flight.csv` at `path`,
/// and the number left out (cut short); or the runs of a runs file. Errors name the file
/// and line.
pub fn runs_in(path: &Path, lib: &Library) -> Result<(Vec<FlownRun>, usize)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    if text.starts_with(RUNS_HEADER) {
        let runs = parse_runs(&text, lib).with_context(|| format!("{}", path.display()))?;
        return Ok((runs, 0));
    }
    let rows = parse(&text).with_context(|| format!("{}", path.display()))?;
    let mut runs = Vec::new();
    let mut cut = 0;
    let mut i = 0;
    while i < rows.len() {
        let j = i + rows[i..]
            .iter()
            .take_while(|r| r.activity == rows[i].activity)
            .count();
        if let Some((id, until_s)) = maneuver_of(&rows[i].activity) {
            if lib.maneuver_index(id).is_none() {
                bail!(
                    "{}: line {}: maneuver {id} is not in library `{}` (was it flown with another?)",
                    path.display(),
                    i + 2,
                    lib.meta.name
                );
            }
            match rows.get(j).filter(|next| next.t_s >= until_s - 1e-6) {
                Some(next) => {
                    let run = run_of(&rows[i], &rows[j - 1], next, until_s);
                    runs.push(FlownRun {
                        maneuver_id: id,
                        dx_m: run.0,
                        dy_m: run.1,
                    });
                }
                None => cut += 1,
            }
        }
        i = j;
    }
    Ok((runs, cut))
}

/// The (dx, dy) from `start` to `until_s`, interpolated between `last` (the maneuver's
/// last row) and `next`, in `start`'s heading frame.
fn run_of(start: &Row, last: &Row, next: &Row, until_s: f64) -> (f64, f64) {
    let span = next.t_s - last.t_s;
    let f = if span > 0.0 {
        ((until_s - last.t_s) / span).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let north = last.north_m + f * (next.north_m - last.north_m);
    let east = last.east_m + f * (next.east_m - last.east_m);
    automaton::frame::heading_frame_from_ned(
        start.heading_rad,
        north - start.north_m,
        east - start.east_m,
    )
}

/// A runs file's text: [`RUNS_HEADER`], then one line a run (`record` names where it came
/// from), in order.
pub fn runs_file(runs: &[(FlownRun, String)]) -> String {
    let mut out = format!("{RUNS_HEADER}\n");
    for (r, from) in runs {
        out.push_str(&format!(
            "{},{},{},{}\n",
            r.maneuver_id,
            r.dx_m,
            r.dy_m,
            from.replace([',', '\n'], "_")
        ));
    }
    out
}

fn parse_runs(text: &str, lib: &Library) -> Result<Vec<FlownRun>> {
    let mut runs = Vec::new();
    for (k, line) in text.lines().enumerate().skip(1) {
        let n = k + 1;
        let f: Vec<&str> = line.splitn(4, ',').collect();
        let (Some(id), Some(dx), Some(dy)) = (
            f.first().and_then(|s| s.parse::<u32>().ok()),
            f.get(1)
                .and_then(|s| s.parse::<f64>().ok())
                .filter(|x| x.is_finite()),
            f.get(2)
                .and_then(|s| s.parse::<f64>().ok())
                .filter(|x| x.is_finite()),
        ) else {
            bail!("line {n}: expected `maneuver_id,dx_m,dy_m,record`, got {line:?}");
        };
        if lib.maneuver_index(id).is_none() {
            bail!(
                "line {n}: maneuver {id} is not in library `{}`",
                lib.meta.name
            );
        }
        runs.push(FlownRun {
            maneuver_id: id,
            dx_m: dx,
            dy_m: dy,
        });
    }
    Ok(runs)
}

/// `(maneuver_id, until_s)` of a record's activity field, None for any other activity.
fn maneuver_of(activity: &str) -> Option<(u32, f64)> {
    let rest = activity.strip_prefix("Maneuver { maneuver_id: ")?;
    let (id, rest) = rest.split_once("; until_s: ")?;
    let until = rest.strip_suffix(" }")?;
    Some((id.parse().ok()?, until.parse().ok()?))
}

/// The rows of a `flight.csv` ([`Record::HEADER`]), checked column by column.
fn parse(text: &str) -> Result<Vec<Row>> {
    let columns = Record::HEADER.split(',').count();
    let mut lines = text.lines();
    let header = lines.next().unwrap_or_default();
    if !header.starts_with("t_s,north_m,east_m,alt_m,heading_deg,")
        || !header.ends_with(",activity")
    {
        bail!("line 1: not a `ma-agent fly --record` flight.csv header");
    }
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate() {
        let n = k + 2;
        // The activity is the last column, quoted; it has no comma.
        let fields: Vec<&str> = line.splitn(columns, ',').collect();
        if fields.len() != columns {
            bail!("line {n}: {} columns, expected {columns}", fields.len());
        }
        let num = |c: usize, name: &str| -> Result<f64> {
            fields[c]
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .with_context(|| {
                    format!("line {n}: column `{name}`: not a number: {:?}", fields[c])
                })
        };
        rows.push(Row {
            t_s: num(0, "t_s")?,
            north_m: num(1, "north_m")?,
            east_m: num(2, "east_m")?,
            heading_rad: num(4, "heading_deg")?.to_radians(),
            activity: fields[columns - 1].trim_matches('"').to_owned(),
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::Activity;

    const HEADER: &str = Record::HEADER.trim_ascii_end();

    /// A row as `fly::control` writes it (the other columns' values do not matter here).
    fn row(t_s: f64, north_m: f64, east_m: f64, heading_deg: f64, activity: &Activity) -> String {
        format!(
            "{t_s:.3},{north_m:.3},{east_m:.3},10.000,{heading_deg:.2},0,0,0,0,0,10,0,1,5.000,3.000,{:?}",
            crate::record::activity_field(activity)
        )
    }

    fn lib() -> Library {
        Library::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../cost-tables/library/ardupilot-heli.toml"
        ))
        .unwrap()
    }

    #[test]
    fn a_maneuver_run_to_its_end_is_one_run_in_its_start_heading_frame() {
        let lib = lib();
        let m = &lib.maneuvers[lib.maneuver_index(24).unwrap()];
        let until_s = 10.0 + m.duration;
        let man = Activity::Maneuver {
            maneuver_id: 24,
            until_s,
        };
        // Heading east: north is the body's left (-y), east its front (+x). Rows every
        // 0.05 s; the maneuver's end falls between its last row and the next.
        let mut csv = vec![HEADER.to_owned()];
        let steps = (m.duration / 0.05).ceil() as usize;
        for k in 0..steps {
            let t = 10.0 + 0.05 * k as f64;
            csv.push(row(
                t,
                -0.1 * k as f64 / steps as f64,
                7.0 * (t - 10.0) / m.duration,
                90.0,
                &man,
            ));
        }
        let t_next = 10.0 + 0.05 * steps as f64;
        csv.push(row(
            t_next,
            -0.1,
            7.0 * (t_next - 10.0) / m.duration,
            90.0,
            &Activity::Done,
        ));
        let path = tempfile::NamedTempFile::new().unwrap();
        std::fs::write(path.path(), csv.join("\n")).unwrap();
        let (runs, cut) = runs_in(path.path(), &lib).unwrap();
        assert_eq!(cut, 0);
        assert_eq!(runs.len(), 1);
        assert!((runs[0].dx_m - 7.0).abs() < 1e-2, "{runs:?}");
        assert!((runs[0].dy_m - 0.1).abs() < 2e-2, "{runs:?}");
    }

    #[test]
    fn a_maneuver_cut_short_is_left_out() {
        let lib = lib();
        let man = Activity::Maneuver {
            maneuver_id: 24,
            until_s: 12.4,
        };
        let csv = [
            HEADER.to_owned(),
            row(10.0, 0.0, 0.0, 0.0, &man),
            row(10.05, 0.2, 0.0, 0.0, &man),
            row(10.10, 0.4, 0.0, 0.0, &Activity::Capture),
        ]
        .join("\n");
        let path = tempfile::NamedTempFile::new().unwrap();
        std::fs::write(path.path(), csv).unwrap();
        assert_eq!(runs_in(path.path(), &lib).unwrap(), (vec![], 1));
    }

    #[test]
    fn the_built_in_ardupilot_library_is_its_characterization_refined_by_its_runs_file() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../cost-tables/library/");
        let characterized =
            Library::load(format!("{dir}ardupilot-heli-characterized.toml")).unwrap();
        let runs_csv = format!("{dir}ardupilot-heli-runs.csv");
        let (runs, _) = runs_in(Path::new(&runs_csv), &characterized).unwrap();
        assert_eq!(runs.len(), 2125);
        let (refined, _) =
            automaton::refine::refine(&characterized, &runs, "", Path::new(&runs_csv)).unwrap();
        let shipped = cost_tables::defaults::Builtin::ArduPilotHeli
            .load()
            .unwrap();
        assert_eq!(shipped.meta.name, "ardupilot-heli");
        assert_eq!(refined.trims, shipped.trims);
        assert_eq!(refined.maneuvers, shipped.maneuvers);
        // Flown on the vehicle it was characterized on: the same identity, picked for it.
        let id = crate::identity::Identity::of_library;
        assert!(id(&shipped).is_some());
        assert_eq!(id(&characterized), id(&shipped));
    }

    #[test]
    fn a_runs_file_reads_back_the_runs_it_was_written_with() {
        let lib = lib();
        let runs = [
            (
                FlownRun {
                    maneuver_id: 24,
                    dx_m: 6.9412345678,
                    dy_m: -0.1,
                },
                "a/flight.csv".to_owned(),
            ),
            (
                FlownRun {
                    maneuver_id: 18,
                    dx_m: 3.0,
                    dy_m: 0.25,
                },
                "b,c/flight.csv".to_owned(),
            ),
        ];
        let path = tempfile::NamedTempFile::new().unwrap();
        std::fs::write(path.path(), runs_file(&runs)).unwrap();
        let (back, cut) = runs_in(path.path(), &lib).unwrap();
        assert_eq!(cut, 0);
        assert_eq!(back, runs.map(|(r, _)| r).to_vec());
        std::fs::write(path.path(), format!("{RUNS_HEADER}\n24,1.0,x,a\n")).unwrap();
        let err = format!("{:#}", runs_in(path.path(), &lib).unwrap_err());
        assert!(err.contains("line 2: expected"), "{err}");
    }

    #[test]
    fn bad_records_are_refused_naming_the_line() {
        let lib = lib();
        let man = Activity::Maneuver {
            maneuver_id: 9999,
            until_s: 12.4,
        };
        for (csv, says) in [
            (
                format!("{HEADER}\n1.0,2.0,x,10,0,0,0,0,0,0,10,0,1,5,3,\"Done\""),
                "line 2: column `east_m`",
            ),
            (format!("{HEADER}\n1.0,2.0"), "line 2: 2 columns"),
            ("a,b\n".to_owned(), "line 1: not a"),
            (
                format!(
                    "{HEADER}\n{}\n{}",
                    row(10.0, 0.0, 0.0, 0.0, &man),
                    row(13.0, 0.0, 0.0, 0.0, &Activity::Done)
                ),
                "line 2: maneuver 9999 is not in library",
            ),
        ] {
            let path = tempfile::NamedTempFile::new().unwrap();
            std::fs::write(path.path(), csv).unwrap();
            let err = format!("{:#}", runs_in(path.path(), &lib).unwrap_err());
            assert!(err.contains(says), "{err}");
        }
    }
}
