//! `ma-agent cache`: what the table cache holds, clearing it, and filling it ahead of the
//! flights.

use anyhow::Result;
use clap::Subcommand;

#[derive(Subcommand, Debug)]
pub enum CacheAction {
    /// Every cached table: file, size, library and kind (hover or pass-through), and the
    /// total.
    List {
        /// One JSON object: `dir`, `tables` (`path`, `bytes`, `library`, `kind`,
        /// `modified_s`), `total_bytes`.
        #[arg(long)]
        json: bool,
    },
    /// Remove every cached table (except one another process is building now).
    Clear,
    /// Build every table `fly` uses with a library ahead of the flights: for each policy,
    /// the hover table and the whole pass-through family (48 members: 4 next distances x
    /// 12 turns), each member warm-started from those before it; cached members are
    /// checked and kept.
    Fill {
        /// Primitive library (as `fly --library`).
        #[arg(long, default_value = "envelope")]
        library: cost_tables::defaults::LibraryArg,
        /// The policies to fill, comma-separated.
        #[arg(
            long,
            value_enum,
            value_delimiter = ',',
            default_value = "robust,nominal"
        )]
        policy: Vec<agent::fly::FlyPolicy>,
        /// The missions' acceptance radius, m (the family's circle is 0.8 of it).
        #[arg(long, default_value_t = 1.0)]
        radius: f64,
        /// The hover table's goal radius, m (as `fly --goal-radius`; default: `fly`'s for
        /// --radius).
        #[arg(long, value_name = "M")]
        goal_radius: Option<f64>,
        /// Control rate the tables are loaded for, Hz (as `fly --rate`).
        #[arg(long, default_value_t = 20.0)]
        rate: f64,
    },
}

/// `ma-agent cache list|clear|fill`. Output closed early (`| head`) is not an error.
pub fn run(action: &CacheAction) -> Result<()> {
    use std::io::Write;
    match write_cache(action, &mut std::io::stdout().lock()) {
        Err(e)
            if e.downcast_ref::<std::io::Error>()
                .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe) =>
        {
            Ok(())
        }
        r => r.and_then(|()| Ok(std::io::stdout().flush()?)),
    }
}

fn write_cache(action: &CacheAction, out: &mut impl std::io::Write) -> Result<()> {
    use cost_tables::cache;
    let dir = cache::cache_dir();
    match action {
        CacheAction::List { json } => {
            let tables = cache::entries()
                .map_err(|e| anyhow::anyhow!("reading the table cache {}: {e}", dir.display()))?;
            let total: u64 = tables.iter().map(|t| t.bytes).sum();
            if *json {
                let v = serde_json::json!({"dir": dir, "tables": tables, "total_bytes": total});
                writeln!(out, "{v}")?;
                return Ok(());
            }
            writeln!(out, "{}", dir.display())?;
            for t in &tables {
                writeln!(
                    out,
                    "{:>9.1} MB  {:<16} {:<13} {}",
                    t.bytes as f64 / 1e6,
                    t.library.as_deref().unwrap_or("?"),
                    t.kind.as_deref().unwrap_or("unreadable"),
                    t.path.file_name().unwrap_or_default().to_string_lossy()
                )?;
            }
            writeln!(out, "{} tables, {:.1} MB", tables.len(), total as f64 / 1e6)?;
        }
        CacheAction::Fill {
            library,
            policy,
            radius,
            goal_radius,
            rate,
        } => {
            fill(library, policy, (*radius, *goal_radius), *rate)?;
        }
        CacheAction::Clear => {
            let (n, bytes) = cache::clear()
                .map_err(|e| anyhow::anyhow!("clearing the table cache {}: {e}", dir.display()))?;
            writeln!(
                out,
                "removed {n} files, {:.1} MB, from {}",
                bytes as f64 / 1e6,
                dir.display()
            )?;
        }
    }
    Ok(())
}

/// `ma-agent cache fill`: the hover table and the family of each policy, with a progress
/// bar, then one line per policy.
fn fill(
    library: &cost_tables::defaults::LibraryArg,
    policies: &[agent::fly::FlyPolicy],
    radii: (f64, Option<f64>),
    rate_hz: f64,
) -> Result<()> {
    super::check_rate(rate_hz)?;
    let lib = library.load()?;
    for &policy in policies {
        let started = std::time::Instant::now();
        let bar = indicatif::ProgressBar::new(0);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} members, ETA {eta} {msg}",
            )
            .expect("progress template"),
        );
        let mut built = 0;
        agent::fly::fill_cache(&lib, policy, radii, rate_hz, &mut |k, n, bin, b| {
            built += usize::from(b);
            bar.set_length(n as u64);
            bar.set_position(k as u64);
            bar.set_message(format!(
                "next {:.0} m, turn {:.0} deg",
                bin.next_m(),
                bin.turn_rad().to_degrees()
            ));
        })?;
        bar.finish_and_clear();
        println!(
            "{library} {policy}: hover table and {} pass-through members ready in {:.1} s ({built} built, {} from the cache), in {}",
            bar.length().unwrap_or(0),
            started.elapsed().as_secs_f64(),
            bar.length().unwrap_or(0) as usize - built,
            cost_tables::cache::cache_dir().display()
        );
    }
    Ok(())
}
