//! `ma-agent bench`: the guidance core's per-step cost, and the decision latency from a
//! state message's arrival to the set-point's departure over loopback TCP.
//!
//! The latency is measured against an in-process vehicle stand-in: a tokio TCP server that
//! writes ATTITUDE + LOCAL_POSITION_NED at 50 Hz (through the `mavlink` crate's framing) and
//! timestamps each state; the agent side is the real `Link` and `Guidance`, answering each
//! state with one SET_POSITION_TARGET_LOCAL_NED whose time_boot_ms echoes the state's.

use crate::guidance::{Estimate, Guidance, Leg};
use crate::link::Link;
use anyhow::{Context, Result};
use mavlink::dialects::ardupilotmega::*;
use mavlink::{MavHeader, MavlinkVersion};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::io::AsyncWriteExt;

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn frame(seq: u8, msg: &MavMessage) -> Vec<u8> {
    let mut b = Vec::with_capacity(64);
    let h = MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: seq,
    };
    let _ = mavlink::write_versioned_msg(&mut b, MavlinkVersion::V2, h, msg);
    b
}

/// The benchmark over `samples` steps of a guidance built for the control period `dt_s`.
pub async fn run(samples: usize, dt_s: f64) -> Result<()> {
    let lib = cost_tables::defaults::Builtin::Paper.load()?;
    let grid = cost_tables::defaults::default_grid(&lib, 0.5);
    let spec = automaton::PolicySpec::robust();
    let settings = automaton::SolverSettings::default();
    let table = cost_tables::cache::load_or_solve(&lib, grid, spec, settings, || {
        eprintln!("bench: building the robust table (first use)...")
    })?;
    let policy = automaton::Policy::new(table, &lib, dt_s)?;
    let legs = vec![Leg {
        north_m: 5.1,
        east_m: 24.9,
        alt_m: 10.0,
        radius_m: 0.5,
        hold_s: 0.0,
        pass_through: false,
    }];

    let mut core = core_step_us(samples, 3.0, || {
        Guidance::new(&policy, &lib, legs.clone(), dt_s)
    });
    // The rollout (`guidance::rollout`) plans near-ties in hover on a pass-through leg:
    // four waypoints passed through (the robust table standing in for their pass-through
    // members), from hover, the same sweep, without and with it.
    let passes: Vec<Leg> = [(5.1, 24.9), (30.0, 10.0), (10.0, -20.0), (-15.0, 5.0)]
        .iter()
        .map(|&(north_m, east_m)| Leg {
            north_m,
            east_m,
            pass_through: true,
            ..legs[0]
        })
        .collect();
    let members = vec![Some(&policy), Some(&policy), Some(&policy), None];
    let passing = |rollout: bool| {
        Guidance::new(&policy, &lib, passes.clone(), dt_s)
            .with_pass_tables(members.clone())
            .with_rollout(rollout)
    };
    let mut plain = core_step_us(samples, 0.0, || passing(false));
    let mut rolled = core_step_us(samples, 0.0, || passing(true));

    // 2. Loopback latency.
    let latencies: Arc<Mutex<Vec<f64>>> = Arc::default();
    let (port, server) = stand_in(samples, latencies.clone()).await?;
    let link = Link::connect(
        &format!("tcp:127.0.0.1:{port}"),
        1,
        191,
        std::time::Duration::from_secs(15),
    )
    .await?;
    let mut g = Guidance::new(&policy, &lib, legs, dt_s);
    answer_states(&link, &mut g, samples).await?;
    link.shutdown();
    server.await??;
    let mut lat = latencies.lock().expect("lock").clone();
    let mut core2 = core.clone();
    println!("ma-agent bench ({samples} samples, robust default table)");
    println!(
        "  guidance core step: p50 {:.2} us, p99 {:.2} us",
        percentile(&mut core2, 0.5),
        percentile(&mut core, 0.99)
    );
    let (mut p2, mut r2) = (plain.clone(), rolled.clone());
    println!(
        "  four pass-through waypoints, from hover: core step p50 {:.2} us, p99 {:.2} us; with the rollout p50 {:.2} us, p99 {:.2} us",
        percentile(&mut p2, 0.5),
        percentile(&mut plain, 0.99),
        percentile(&mut r2, 0.5),
        percentile(&mut rolled, 0.99)
    );
    if lat.is_empty() {
        anyhow::bail!("no set-point came back");
    }
    let n = lat.len();
    let (p50, p99) = (percentile(&mut lat, 0.5), percentile(&mut lat, 0.99));
    println!("  state in -> set-point out over loopback TCP: {n} answered, p50 {p50:.0} us, p99 {p99:.0} us");
    Ok(())
}

/// The guidance core's per-step cost, us, on `samples` estimates sweeping distance and
/// bearing at `u_m_s` forward, each from a fresh core `make` builds.
fn core_step_us<'a>(samples: usize, u_m_s: f64, make: impl Fn() -> Guidance<'a>) -> Vec<f64> {
    let mut core = Vec::with_capacity(samples);
    for i in 0..samples {
        let mut g = make();
        let a = i as f64 * 0.37;
        let est = Estimate {
            t_s: 0.0,
            north_m: 20.0 * a.cos(),
            east_m: 20.0 * a.sin(),
            alt_m: 10.0,
            heading_rad: (a * 1.7) % 3.1,
            u_m_s,
            v_m_s: 0.0,
            r_rad_s: 0.0,
        };
        let t0 = Instant::now();
        std::hint::black_box(g.step(&est));
        core.push(t0.elapsed().as_secs_f64() * 1e6);
    }
    core
}

/// The vehicle stand-in on a free loopback port: HEARTBEAT, then ATTITUDE and
/// LOCAL_POSITION_NED at 50 Hz for `samples` + 50 states, each timestamped; every
/// set-point that echoes a state's time_boot_ms adds its latency, us, to `latencies`.
async fn stand_in(
    samples: usize,
    latencies: Arc<Mutex<Vec<f64>>>,
) -> Result<(u16, tokio::task::JoinHandle<Result<()>>)> {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await?;
    let port = listener.local_addr()?.port();
    let sent: Arc<Mutex<HashMap<u32, Instant>>> = Arc::default();
    let (s2, l2) = (sent.clone(), latencies);
    let server = tokio::spawn(async move {
        let (stream, _) = listener.accept().await?;
        stream.set_nodelay(true)?;
        let (read, mut write) = stream.into_split();
        let reader = tokio::spawn(async move {
            let mut r = mavlink::AsyncMavlinkReader::new(read);
            while let Ok((_, msg)) = r.read_any_message::<MavMessage>().await {
                if let MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp) = msg {
                    if let Some(t) = s2.lock().expect("lock").remove(&sp.time_boot_ms) {
                        l2.lock()
                            .expect("lock")
                            .push(t.elapsed().as_secs_f64() * 1e6);
                    }
                }
            }
        });
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 4,
            mavtype: MavType::MAV_TYPE_HELICOPTER,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        });
        write.write_all(&frame(0, &hb)).await?;
        let mut tick = tokio::time::interval(Duration::from_millis(20));
        for k in 1..=(samples as u32 + 50) {
            tick.tick().await;
            if k % 50 == 0 {
                write.write_all(&frame(k as u8, &hb)).await?;
            }
            let att = MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: k,
                yaw: 0.3,
                ..Default::default()
            });
            let a = k as f32 * 0.01;
            let pos = MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                time_boot_ms: k,
                x: 10.0 * a.cos(),
                y: 10.0 * a.sin(),
                z: -10.0,
                vx: 3.0,
                ..Default::default()
            });
            write.write_all(&frame(k as u8, &att)).await?;
            let bytes = frame(k as u8, &pos);
            s2_insert(&sent, k);
            write.write_all(&bytes).await?;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
        reader.abort();
        anyhow::Ok(())
    });
    fn s2_insert(sent: &Arc<Mutex<HashMap<u32, Instant>>>, k: u32) {
        sent.lock().expect("lock").insert(k, Instant::now());
    }
    Ok((port, server))
}

/// The agent's side: each state answered with the core's set-point, `samples` of them
/// (stopping before the stand-in closes its end, so that the link is not reported dropped).
async fn answer_states(link: &Link, g: &mut Guidance<'_>, samples: usize) -> Result<()> {
    let mut ticks = link.ticks.clone();
    let mut answered = 0usize;
    // Every sample answered: stop before the stand-in closes its end, so that the
    // link is not reported dropped and re-opened.
    while answered < samples {
        answered += 1;
        if tokio::time::timeout(Duration::from_secs(2), ticks.changed())
            .await
            .is_err()
        {
            break;
        }
        let (t_s, north_m, east_m, alt_m) = link.read(|s| s.position()).context("state")?;
        let est = Estimate {
            t_s,
            north_m,
            east_m,
            alt_m,
            heading_rad: 0.3,
            u_m_s: 3.0,
            v_m_s: 0.0,
            r_rad_s: 0.0,
        };
        let out = g.step(&est);
        let sp = out.setpoint;
        if link
            .velocity_body(sp.u_m_s, sp.v_m_s, 0.0, sp.r_rad_s)
            .await
            .is_err()
        {
            break; // the stand-in closed the link: done
        }
    }
    Ok(())
}
