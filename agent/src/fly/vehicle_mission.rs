//! The vehicle's own mission (`--from-vehicle`): downloaded once the vehicle is met, with
//! its item 0 as home (for the tables built while it readies), then with the home it
//! reports.

use super::warn_skipped;
use super::FlyOptions;
use crate::link::Link;
use anyhow::Result;
use missions::{GeoPoint, Mission};

/// The vehicle's mission, downloaded. ArduPilot's item 0 is home (PX4 has no home slot),
/// so the flight's items start at 1 there, and home is that item where it holds a
/// position, else unknown (the first waypoint stands in, as for a file without home) until
/// [`with_home`]. Unsupported items are refused here, before any wait, unless
/// `--skip-unsupported` (warned of by [`with_home`], once).
pub(super) async fn download(link: &Link, url: &str, opts: &FlyOptions) -> Result<Mission> {
    let items = link.download_mission().await?;
    let (rest, first_seq, home) = match items.split_first() {
        Some((home, rest)) if link.read(|s| s.is_ardupilot()) => {
            let p = home.params;
            let home = (p[4] != 0.0 || p[5] != 0.0).then_some(GeoPoint {
                lat_deg: p[4],
                lon_deg: p[5],
                alt_amsl_m: p[6],
            });
            (rest, 1, home)
        }
        _ => (&items[..], 0, None),
    };
    eprintln!(
        "ma-agent: downloaded {} mission items from the vehicle",
        rest.len()
    );
    let source = format!("vehicle {url}");
    Ok(if opts.skip_unsupported {
        missions::from_items_skipping(rest, first_seq, home, &source)?
    } else {
        missions::from_items(rest, first_seq, home, &source)?
    })
}

/// The downloaded mission with the home the vehicle reports (lat, lon deg, alt AMSL m),
/// each item `--skip-unsupported` left out warned of.
pub(super) fn with_home(
    mission: Mission,
    (lat_deg, lon_deg, alt_amsl_m): (f64, f64, f64),
) -> Mission {
    warn_skipped(Mission {
        home: Some(GeoPoint {
            lat_deg,
            lon_deg,
            alt_amsl_m,
        }),
        ..mission
    })
}
