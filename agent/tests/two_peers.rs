//! Two peers in one process (issue 13, item 5): the whole `ma-agent fly` (`agent::fly::fly`)
//! against the simulated vehicle's own MAVLink edge (`simulator::link::serve`) over
//! loopback TCP, directly and through a proxy that drops a seeded fifth of the frames each
//! way (whole frames, as a lossy radio loses them). Real sockets and real framing; both
//! peers' code is what the binaries run.

use agent::fly::{fly, FlyOptions};
use std::path::PathBuf;
use std::time::Duration;
use tokio::io::AsyncWriteExt;

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free loopback port")
}

/// The paper example's vehicle: 10 m up, flying north at 3 m/s, seed 1.
fn start_vehicle(speedup: f64) -> (tokio::task::JoinHandle<()>, u16) {
    use simulator::vehicle::{Airborne, Vehicle, VehicleConfig};
    let cfg = VehicleConfig {
        airborne: Some(Airborne {
            north_m: 0.0,
            east_m: 0.0,
            alt_m: 10.0,
            heading_deg: 0.0,
            speed_m_s: 3.0,
        }),
        seed: 1,
        ..VehicleConfig::default()
    };
    let port = free_port();
    let link = simulator::link::LinkConfig {
        tcp: vec![format!("127.0.0.1:{port}").parse().expect("address")],
        udp: Vec::new(),
        speedup,
        tlog: None,
        duration_s: None,
        signing_key: None,
        state_dir: None,
    };
    let task = tokio::spawn(async move {
        let _ = simulator::link::serve(Vehicle::new(cfg), link).await;
    });
    (task, port)
}

/// Forward whole MAVLink frames from `from` to `to`, dropping each with probability `p`
/// (a seeded xorshift, so a failing run replays).
async fn forward(
    from: tokio::net::tcp::OwnedReadHalf,
    mut to: tokio::net::tcp::OwnedWriteHalf,
    p: f64,
    mut seed: u64,
) {
    let mut r = mavlink::AsyncMavlinkReader::new(from);
    loop {
        match r
            .read_any_raw_message::<mavlink::dialects::ardupilotmega::MavMessage>()
            .await
        {
            Ok(raw) => {
                let bytes = match &raw {
                    mavlink::MAVLinkMessageRaw::V1(m) => m.raw_bytes(),
                    mavlink::MAVLinkMessageRaw::V2(m) => m.raw_bytes(),
                };
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                if (seed >> 11) as f64 / (1u64 << 53) as f64 >= p
                    && to.write_all(bytes).await.is_err()
                {
                    return;
                }
            }
            Err(mavlink::error::MessageReadError::Io(_)) => return,
            Err(_) => continue,
        }
    }
}

/// A TCP proxy on a new port to `upstream`, dropping frames with probability `p`.
async fn lossy_proxy(upstream: u16, p: f64, seed: u64) -> u16 {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("proxy port");
    let port = listener.local_addr().expect("address").port();
    tokio::spawn(async move {
        let mut n = 0u64;
        while let Ok((client, _)) = listener.accept().await {
            n += 1;
            let mut vehicle = None;
            for _ in 0..50 {
                if let Ok(s) = tokio::net::TcpStream::connect(("127.0.0.1", upstream)).await {
                    vehicle = Some(s);
                    break;
                }
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
            let Some(vehicle) = vehicle else { return };
            let _ = (client.set_nodelay(true), vehicle.set_nodelay(true));
            let (cr, cw) = client.into_split();
            let (vr, vw) = vehicle.into_split();
            tokio::spawn(forward(cr, vw, p, seed.wrapping_add(2 * n) | 1));
            tokio::spawn(forward(vr, cw, p, seed.wrapping_add(2 * n + 1) | 1));
        }
    });
    port
}

fn options(port: u16) -> FlyOptions {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    FlyOptions {
        mission: Some(root.join("missions/paper-example.waypoints")),
        connect: Some(format!("tcp:127.0.0.1:{port}")),
        policy: agent::fly::FlyPolicy::Robust,
        table: None,
        library: None,
        radius_m: 0.5,
        goal_radius_m: None,
        speedup: None,
        max_range_m: 1000.0,
        timeout_s: 120.0,
        system_id: 1,
        component_id: 191,
        record: None,
        rate_hz: 20.0,
        stop_at_waypoints: false,
        ready_timeout: Duration::from_secs(60),
        // Not resumed from an earlier run's journal (a finished flight removes its own).
        restart: true,
        pass_tables: false,
        pass_family: false,
        pass_wait: Duration::from_secs(600),
        skip_unsupported: false,
        aim: false,
        align_course: true,
        rollout: true,
        stop_handover: true,
        lead_s: 0.0,
        max_laps: 100,
        max_speed_m_s: None,
        signing: None,
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_agent_flies_the_paper_example_against_the_in_process_vehicle() {
    let (vehicle, port) = start_vehicle(20.0);
    let summary = fly(options(port)).await.expect("the flight runs");
    vehicle.abort();
    assert!(summary.reached, "{summary:?}");
    let err = summary.final_error_m.expect("an error at the end");
    assert!(err <= 0.5, "{summary:?}");
    assert!(summary.flight_time_s > 5.0 && summary.flight_time_s < 60.0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_agent_flies_through_a_link_that_drops_a_fifth_of_the_frames() {
    let (vehicle, port) = start_vehicle(10.0);
    let proxy = lossy_proxy(port, 0.2, 0x9e37_79b9_7f4a_7c15).await;
    let summary = fly(options(proxy)).await.expect("the flight runs");
    vehicle.abort();
    assert!(summary.reached, "{summary:?}");
    assert!(
        summary.final_error_m.expect("an error") <= 0.5,
        "{summary:?}"
    );
}
