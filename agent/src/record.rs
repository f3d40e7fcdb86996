//! `ma-agent fly --record DIR`: the flight as it was flown.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// The flight record, streamed: `flight.csv` is created with its header before the
/// vehicle is contacted and gets a row per control step, flushed every second of flight,
/// so a killed agent leaves what it flew; `flight.svg` is drawn at the end.
pub struct Record {
    dir: PathBuf,
    csv: std::io::BufWriter<std::fs::File>,
    /// (east, north) of every row, for the figure.
    flown: Vec<(f64, f64)>,
}

/// A guidance activity as the record's last column: its `{:?}`, commas as semicolons (the
/// column is quoted, but a reader splitting on commas needs none); `flown` parses it back.
pub fn activity_field(activity: &crate::guidance::Activity) -> String {
    format!("{activity:?}").replace(',', ";")
}

impl Record {
    /// The CSV header; `flown` reads the columns back by it.
    pub const HEADER: &'static str = "t_s,north_m,east_m,alt_m,heading_deg,u_m_s,v_m_s,r_rad_s,cmd_u_m_s,cmd_v_m_s,cmd_alt_m,cmd_r_rad_s,waypoint,distance_m,time_to_go_s,activity\n";

    pub fn create(dir: &Path) -> Result<Record> {
        use std::io::Write;
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = dir.join("flight.csv");
        let file =
            std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?;
        let mut csv = std::io::BufWriter::new(file);
        csv.write_all(Self::HEADER.as_bytes())
            .and_then(|()| csv.flush())
            .with_context(|| format!("writing {}", path.display()))?;
        Ok(Record {
            dir: dir.to_owned(),
            csv,
            flown: Vec::new(),
        })
    }

    pub fn row(&mut self, north_m: f64, east_m: f64, line: &str) -> Result<()> {
        use std::io::Write;
        self.flown.push((east_m, north_m));
        writeln!(self.csv, "{line}").context("writing flight.csv")
    }

    pub fn flush(&mut self) -> Result<()> {
        use std::io::Write;
        self.csv.flush().context("writing flight.csv")
    }

    /// Flush the CSV and draw the flown path over the planned one.
    pub fn finish(
        mut self,
        plan: Option<&automaton::plan::Plan>,
        goals: &[(f64, f64, f64)],
        policy: &str,
    ) -> Result<()> {
        self.flush()?;
        let svg = self.dir.join("flight.svg");
        let plans: Vec<cost_tables::figures::PlanFigure> = plan
            .map(|p| cost_tables::figures::PlanFigure {
                label: "planned, first waypoint",
                plan: p,
            })
            .into_iter()
            .collect();
        cost_tables::figures::flight_svg(
            &svg,
            &format!("ma-agent flight ({policy})"),
            &plans,
            &[("flown", std::mem::take(&mut self.flown))],
            goals,
        )
        .map_err(|e| anyhow::anyhow!("drawing {}: {e}", svg.display()))?;
        eprintln!(
            "ma-agent: recorded {} and {}",
            self.dir.join("flight.csv").display(),
            svg.display()
        );
        Ok(())
    }
}
