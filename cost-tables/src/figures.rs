//! SVG figures: planned paths as in the paper's Fig. 1 (coasting solid, maneuvers dashed
//! straight segments, east to the right and north up) and a time-to-go heat map per trim.

use std::path::Path;

use automaton::grid::UNREACHABLE_ABOVE;
use automaton::plan::Plan;
use automaton::policy::Action;
use automaton::CostTable;
use plotters::prelude::*;

type DrawResult<T> = Result<T, Box<dyn std::error::Error>>;

/// One plan to draw, with its legend label.
pub struct PlanFigure<'a> {
    pub label: &'a str,
    pub plan: &'a Plan,
}

const COLORS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// Draws plans from their start to a goal circle.
pub fn plans_svg(
    path: &Path,
    title: &str,
    plans: &[PlanFigure],
    goal: (f64, f64),
    radius_m: f64,
) -> DrawResult<()> {
    // Bounds in (east, north), square aspect.
    let mut pts: Vec<(f64, f64)> = vec![(goal.1, goal.0)];
    for p in plans {
        pts.extend(p.plan.path.iter().map(|(_, q)| (q.east_m, q.north_m)));
    }
    let (xr, yr) = square_ranges(&pts);
    let root = SVGBackend::new(path, (800, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(xr, yr)?;
    chart
        .configure_mesh()
        .x_desc("east (m)")
        .y_desc("north (m)")
        .draw()?;
    chart
        .draw_series(LineSeries::new(
            goal_ring(goal.0, goal.1, radius_m),
            BLACK.stroke_width(2),
        ))?
        .label("goal")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, BLACK.stroke_width(2)));
    for (i, f) in plans.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let mut first = true;
        for a in &f.plan.actions {
            match a.action {
                Action::Coast { .. } => {
                    // The poses recorded during this coast.
                    let seg: Vec<(f64, f64)> = f
                        .plan
                        .path
                        .iter()
                        .map(|(_, p)| *p)
                        .skip_while(|p| *p != a.start)
                        .take_while(|p| *p != a.end)
                        .chain(std::iter::once(a.end))
                        .map(|p| (p.east_m, p.north_m))
                        .collect();
                    let s = chart.draw_series(LineSeries::new(seg, color.stroke_width(2)))?;
                    if first {
                        s.label(format!("{} ({:.2} s)", f.label, f.plan.predicted_time_s))
                            .legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                            });
                        first = false;
                    }
                }
                Action::Maneuver { .. } => {
                    let seg = vec![
                        (a.start.east_m, a.start.north_m),
                        (a.end.east_m, a.end.north_m),
                    ];
                    chart.draw_series(DashedLineSeries::new(seg, 6, 4, color.stroke_width(2)))?;
                }
            }
        }
        if let Some((_, s)) = f.plan.path.first() {
            chart.draw_series(std::iter::once(Circle::new(
                (s.east_m, s.north_m),
                4,
                color.filled(),
            )))?;
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

/// Heat map of time-to-go per trim: one panel per trim, bearing on x, distance on y.
pub fn heatmap_svg(path: &Path, table: &CostTable) -> DrawResult<()> {
    let g = table.header.grid;
    let cols = 5;
    let rows = g.n_trims.div_ceil(cols);
    let root =
        SVGBackend::new(path, (cols as u32 * 260, rows as u32 * 240 + 40)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, body) = root.split_vertically(40);
    top.titled(
        &format!(
            "time-to-go (s) of {} / {:?}, bearing (deg) x distance (m); white = unreachable",
            table.header.library_name, table.header.policy.kind
        ),
        ("sans-serif", 18),
    )?;
    let finite = table
        .values
        .iter()
        .copied()
        .filter(|v| *v < UNREACHABLE_ABOVE);
    let vmax = finite.fold(0.0f32, f32::max).max(1e-3);
    // Down-sample to at most 36 x 40 cells per panel to keep the file small.
    let bstep = g.n_bearing.div_ceil(36);
    let dstep = g.n_d.div_ceil(40);
    for (q, panel) in body
        .split_evenly((rows, cols))
        .into_iter()
        .enumerate()
        .take(g.n_trims)
    {
        let mut chart = ChartBuilder::on(&panel)
            .caption(
                format!("trim {}", table.header.trim_ids[q]),
                ("sans-serif", 14),
            )
            .margin(6)
            .x_label_area_size(20)
            .y_label_area_size(30)
            .build_cartesian_2d(-180.0..180.0f64, 0.0..g.d_max_m())?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(5)
            .y_labels(5)
            .draw()?;
        let slab = table.slab(q);
        let db = g.bearing_step_rad().to_degrees() * bstep as f64;
        let dd = g.dd_m * dstep as f64;
        let mut cells = Vec::new();
        for k in (0..g.n_d).step_by(dstep) {
            for m in (0..g.n_bearing).step_by(bstep) {
                let v = slab[k * g.n_bearing + m];
                let b = g.bearing(m).to_degrees();
                let d = g.distance(k);
                let color = if v >= UNREACHABLE_ABOVE {
                    WHITE
                } else {
                    ramp(v / vmax)
                };
                cells.push(Rectangle::new([(b, d), (b + db, d + dd)], color.filled()));
            }
        }
        chart.draw_series(cells)?;
    }
    root.present()?;
    Ok(())
}

/// Dark blue (0) to yellow (1).
fn ramp(t: f32) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let lerp = |a: f32, b: f32| (a + (b - a) * t) as u8;
    RGBColor(lerp(40.0, 250.0), lerp(20.0, 230.0), lerp(120.0, 30.0))
}

/// Flown tracks (label, points as (east, north)) over planned paths and goal circles: the
/// open- and closed-loop figures (paper Figs. 2-3 style). Tracks with the same label share a
/// colour and one legend entry. `goals` are (north, east, radius).
pub fn flight_svg(
    path: &Path,
    title: &str,
    plans: &[PlanFigure],
    flown: &[(&str, Vec<(f64, f64)>)],
    goals: &[(f64, f64, f64)],
) -> DrawResult<()> {
    let mut pts: Vec<(f64, f64)> = flown.iter().flat_map(|(_, t)| t.iter().copied()).collect();
    pts.extend(goals.iter().map(|g| (g.1, g.0)));
    for p in plans {
        pts.extend(p.plan.path.iter().map(|(_, q)| (q.east_m, q.north_m)));
    }
    let (xr, yr) = square_ranges(&pts);
    let root = SVGBackend::new(path, (800, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(xr, yr)?;
    chart
        .configure_mesh()
        .x_desc("east (m)")
        .y_desc("north (m)")
        .draw()?;
    for &(n, e, r) in goals {
        chart.draw_series(LineSeries::new(goal_ring(n, e, r), BLACK.stroke_width(2)))?;
    }
    let mut labels: Vec<&str> = Vec::new();
    for (label, track) in flown {
        let known = labels.iter().position(|l| l == label);
        let k = known.unwrap_or(labels.len());
        let color = COLORS[k % COLORS.len()];
        let s = chart.draw_series(LineSeries::new(
            track.iter().copied(),
            color.mix(0.7).stroke_width(1),
        ))?;
        if known.is_none() {
            labels.push(label);
            s.label(*label).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        }
        if let Some(&p0) = track.first() {
            chart.draw_series(std::iter::once(Circle::new(p0, 3, color.filled())))?;
        }
    }
    for (i, f) in plans.iter().enumerate() {
        let color = COLORS[(labels.len() + i) % COLORS.len()];
        let seg: Vec<(f64, f64)> = f
            .plan
            .path
            .iter()
            .map(|(_, p)| (p.east_m, p.north_m))
            .collect();
        chart
            .draw_series(DashedLineSeries::new(seg, 6, 4, color.stroke_width(2)))?
            .label(format!("{} ({:.2} s)", f.label, f.plan.predicted_time_s))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

/// Square plotting ranges (east, north) around the points, with a 10 % margin.
fn square_ranges(pts: &[(f64, f64)]) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in pts {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    let span = (x1 - x0).max(y1 - y0).max(2.0) * 1.1;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    (
        cx - span / 2.0..cx + span / 2.0,
        cy - span / 2.0..cy + span / 2.0,
    )
}

/// The goal circle as (east, north) points.
fn goal_ring(north_m: f64, east_m: f64, radius_m: f64) -> Vec<(f64, f64)> {
    (0..=64)
        .map(|i| {
            let a = i as f64 / 64.0 * std::f64::consts::TAU;
            (east_m + radius_m * a.sin(), north_m + radius_m * a.cos())
        })
        .collect()
}
