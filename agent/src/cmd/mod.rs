//! The subcommands of the `ma-agent` binary: their arguments (clap) and how each runs.
//! The library crate does the work; these turn arguments into its options and its
//! results into lines or JSON.

pub mod cache;
pub mod characterize;
pub mod fly;
pub mod refine;

/// The agent's runtime: two worker threads (the machines it runs on have few cores; the
/// table builds run on their own threads).
pub fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    Ok(tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?)
}

/// `--rate HZ` checked: within 1..100 Hz (ArduPilot asks for set-points at 1 Hz at least).
pub fn check_rate(rate_hz: f64) -> anyhow::Result<()> {
    if !(1.0..=100.0).contains(&rate_hz) {
        anyhow::bail!(
            "--rate must be within 1..100 Hz (ArduPilot asks for at least 1 Hz set-points)"
        );
    }
    Ok(())
}

/// `--ready-timeout S` as a duration: a positive number of seconds.
pub fn ready_timeout(s: f64) -> anyhow::Result<std::time::Duration> {
    std::time::Duration::try_from_secs_f64(s)
        .ok()
        .filter(|d| !d.is_zero())
        .ok_or_else(|| anyhow::anyhow!("--ready-timeout must be a positive number of seconds"))
}
