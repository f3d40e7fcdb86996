//! The bundled simulator that `fly` starts without `--connect`: its sidecar
//! `NAME.sim.toml` (start state, seed, wind, home) and the `xcell-sim` process.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;
use tokio::io::AsyncBufReadExt;

/// The sidecar `NAME.sim.toml` beside a mission: how the bundled simulator starts.
#[derive(Clone, Debug, Default, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct SimSidecar {
    /// `N,E,ALT,HEADING_DEG,SPEED`, as `xcell-sim --airborne`.
    pub airborne: Option<String>,
    pub seed: Option<u64>,
    /// `SPEED,FROM_DEG`.
    pub wind: Option<String>,
    pub gust: Option<f64>,
    /// Relative spread of the physical parameters, as `xcell-sim --param-spread`.
    pub param_spread: Option<f64>,
    pub speedup: Option<f64>,
    /// `LAT,LON,ALT_AMSL`, as `xcell-sim --home`. Default: the mission's home (WPL item 0,
    /// a plan's `plannedHomePosition`), else the simulator's (ArduPilot SITL's CMAC).
    pub home: Option<String>,
    /// Signing of the bundled simulator's links: not a sidecar key, the agent's own
    /// `--signing-key`/`--passphrase`.
    #[serde(skip)]
    pub signing: Option<crate::link::SigningArg>,
}

pub(super) fn sidecar_path(mission: &Path) -> PathBuf {
    let stem = mission
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("mission");
    mission.with_file_name(format!("{stem}.sim.toml"))
}

pub(super) fn load_sidecar(mission: &Path) -> Result<SimSidecar> {
    let p = sidecar_path(mission);
    if !p.exists() {
        return Ok(SimSidecar::default());
    }
    let text = std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
    toml::from_str(&text).with_context(|| format!("{}: not a valid simulator sidecar", p.display()))
}

/// The bundled simulator, stopped when dropped.
pub(crate) struct BundledSim {
    child: tokio::process::Child,
}

impl Drop for BundledSim {
    fn drop(&mut self) {
        let _ = self.child.start_kill();
    }
}

pub(crate) async fn start_bundled_sim(
    side: &SimSidecar,
    speedup: f64,
) -> Result<(BundledSim, String)> {
    let exe = std::env::current_exe().context("locating ma-agent")?;
    // The xcell-sim binary next to ma-agent (a workspace build), else the same simulator
    // built into ma-agent (an installed ma-agent alone).
    let sibling = exe.with_file_name(format!("xcell-sim{}", std::env::consts::EXE_SUFFIX));
    let mut cmd = if sibling.exists() {
        tokio::process::Command::new(&sibling)
    } else {
        let mut c = tokio::process::Command::new(&exe);
        c.arg("xcell-sim");
        c
    };
    let sim = if sibling.exists() { sibling } else { exe };
    // --exit-with-stdin and a piped stdin: the simulator goes with us even after SIGKILL.
    cmd.args([
        "--tcp",
        "127.0.0.1:0",
        "--speedup",
        &speedup.to_string(),
        "--exit-with-stdin",
    ]);
    if let Some(a) = &side.airborne {
        cmd.args(["--airborne", a]);
    }
    if let Some(s) = side.seed {
        cmd.args(["--seed", &s.to_string()]);
    }
    if let Some(w) = &side.wind {
        cmd.args(["--wind", w]);
    }
    if let Some(g) = side.gust {
        cmd.args(["--gust", &g.to_string()]);
    }
    if let Some(p) = side.param_spread {
        cmd.args(["--param-spread", &p.to_string()]);
    }
    if let Some(h) = &side.home {
        // One argument: a southern latitude starts with '-'.
        cmd.arg(format!("--home={h}"));
    }
    if let Some(s) = &side.signing {
        cmd.args(s.sim_args());
    }
    cmd.stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .kill_on_drop(true);
    let mut child = cmd
        .spawn()
        .with_context(|| format!("starting {}", sim.display()))?;
    let stdout = child.stdout.take().context("simulator stdout")?;
    let mut lines = tokio::io::BufReader::new(stdout).lines();
    let line = tokio::time::timeout(Duration::from_secs(10), lines.next_line())
        .await
        .context("the simulator did not start within 10 s")??
        .context("the simulator exited at start")?;
    let port = line
        .strip_prefix("xcell-sim: listening on tcp:")
        .context("unexpected simulator output")?
        .rsplit(':')
        .next()
        .context("no port")?
        .to_owned();
    tokio::spawn(async move { while let Ok(Some(_)) = lines.next_line().await {} });
    Ok((BundledSim { child }, format!("tcp:127.0.0.1:{port}")))
}

/// The vehicle to fly: `connect` (a real vehicle or a SITL), else the bundled simulator
/// started in the sidecar's state at `speedup`; then the link, signed with
/// `side.signing`, once its HEARTBEAT is heard within `heartbeat_timeout`. Shared by `fly`
/// and `characterize`. Returns the simulator (stopped when dropped), the link and its URL.
pub(crate) async fn open_vehicle(
    connect: Option<&str>,
    side: &SimSidecar,
    speedup: f64,
    (system_id, component_id): (u8, u8),
    heartbeat_timeout: Duration,
) -> Result<(Option<BundledSim>, crate::link::Link, String)> {
    let (sim, url) = match connect {
        Some(u) => (None, u.to_owned()),
        None => {
            let (sim, url) = start_bundled_sim(side, speedup).await?;
            eprintln!("ma-agent: started the bundled simulator on {url} (speed-up {speedup})");
            (Some(sim), url)
        }
    };
    let link = crate::link::Link::connect_signed(
        &url,
        system_id,
        component_id,
        heartbeat_timeout,
        side.signing.as_ref(),
    )
    .await?;
    Ok((sim, link, url))
}
