//! The report written beside a characterized library, and the date in its meta.

use super::CharacterizeSummary;
use automaton::library::Library;

/// Days since 1970-01-01 to a civil (year, month, day), Howard Hinnant's `civil_from_days`.
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

pub(super) fn today_utc() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64);
    let (y, m, d) = civil_from_days(secs.div_euclid(86_400));
    format!("{y:04}-{m:02}-{d:02}")
}

/// The report beside the library: what each primitive was commanded and what it flew.
pub(super) fn report_markdown(lib: &Library, s: &CharacterizeSummary, runs: usize) -> String {
    let mut md = format!(
        "# Library `{}` characterized over MAVLink\n\nVehicle: {}. {runs} runs per primitive \
         ({} flown in this session, {} from the journal, {} maneuver runs that did not \
         settle left out), {:.0} s of vehicle time, {:.0} s wall, state every {:.3} s. \
         Rules: `automaton::steady` (as `xcell-sim characterize`).\n\n",
        lib.meta.name,
        lib.meta.vehicle,
        s.runs_flown,
        s.runs_resumed,
        s.runs_not_settled,
        s.vehicle_time_s,
        s.wall_time_s,
        s.sample_interval_s
    );
    md.push_str(&lib.markdown_tables());
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(20_803), (2026, 12, 16));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
    }
}
