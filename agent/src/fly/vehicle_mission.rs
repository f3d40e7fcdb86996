//! The vehicle's own mission (`--from-vehicle`): downloaded once the vehicle is met, known
//! first from its item 0 as home (for the tables built while it readies), then with the
//! home it reports.

use super::warn_skipped;
use super::FlyOptions;
use crate::link::Link;
use anyhow::Result;
use missions::Mission;

/// `--from-vehicle`: the vehicle's mission items, downloaded once it is met, and the
/// mission as known before its home is ([`early_vehicle_mission`]).
pub(super) async fn download_early(
    link: &Link,
    url: &str,
    o: &FlyOptions,
) -> Result<(Vec<missions::RawItem>, Mission)> {
    let items = link.download_mission().await?;
    eprintln!(
        "ma-agent: downloaded {} mission items from the vehicle",
        items
            .len()
            .saturating_sub(usize::from(link.read(|s| s.is_ardupilot())))
    );
    let early = early_vehicle_mission(link, &items, url, o)?;
    Ok((items, early))
}

/// The vehicle's own mission items after its home slot, and the first one's number:
/// ArduPilot's item 0 is home (PX4 has no home slot), so the flight's items start at 1
/// there.
fn after_home<'i>(link: &Link, items: &'i [missions::RawItem]) -> (&'i [missions::RawItem], u32) {
    if link.read(|s| s.is_ardupilot()) && !items.is_empty() {
        (&items[1..], 1)
    } else {
        (items, 0)
    }
}

/// The vehicle's own mission as known before it is ready, for its tables: home is its
/// item 0 (ArduPilot's home slot) where that holds a position, else unknown (the first
/// waypoint stands in, as for a file without home). Unsupported items are refused here,
/// before any wait, unless `--skip-unsupported` (warned of later, once).
fn early_vehicle_mission(
    link: &Link,
    items: &[missions::RawItem],
    url: &str,
    opts: &FlyOptions,
) -> Result<Mission> {
    let (rest, first_seq) = after_home(link, items);
    let home = (first_seq == 1)
        .then(|| items[0].params)
        .filter(|p| p[4] != 0.0 || p[5] != 0.0)
        .map(|p| missions::GeoPoint {
            lat_deg: p[4],
            lon_deg: p[5],
            alt_amsl_m: p[6],
        });
    let source = format!("vehicle {url}");
    Ok(if opts.skip_unsupported {
        missions::from_items_skipping(rest, first_seq, home, &source)?
    } else {
        missions::from_items(rest, first_seq, home, &source)?
    })
}

/// The vehicle's own mission (`--from-vehicle`), from the items downloaded when it was
/// met, with the home it reports.
pub(super) fn vehicle_mission(
    link: &Link,
    items: &[missions::RawItem],
    home: (f64, f64, f64),
    url: &str,
    opts: &FlyOptions,
) -> Result<Mission> {
    let (items, first_seq) = after_home(link, items);
    let home_geo = missions::GeoPoint {
        lat_deg: home.0,
        lon_deg: home.1,
        alt_amsl_m: home.2,
    };
    let source = format!("vehicle {url}");
    Ok(if opts.skip_unsupported {
        warn_skipped(missions::from_items_skipping(
            items,
            first_seq,
            Some(home_geo),
            &source,
        )?)
    } else {
        missions::from_items(items, first_seq, Some(home_geo), &source)?
    })
}
