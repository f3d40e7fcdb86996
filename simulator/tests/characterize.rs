//! The characterization campaign: deterministic, and the committed default library is
//! exactly what it writes.

use automaton::library::Library;
use simulator::characterize::{characterize, CampaignConfig};

fn committed() -> (String, Library) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../cost-tables/library/xcell.toml"
    );
    (
        std::fs::read_to_string(path).unwrap(),
        Library::load(path).unwrap(),
    )
}

#[test]
fn committed_library_is_what_the_campaign_writes() {
    let lib = characterize(&CampaignConfig::default(), &|_, _| {}).unwrap();
    assert_eq!(
        lib.to_toml(),
        committed().0,
        "regenerate with `xcell-sim characterize --out cost-tables/library/xcell.toml`"
    );
}

#[test]
fn committed_envelope_library_is_what_the_campaign_writes() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../cost-tables/library/xcell-envelope.toml"
    );
    let cfg = CampaignConfig {
        catalog: automaton::catalog::Catalog::envelope(),
        ..CampaignConfig::default()
    };
    let lib = characterize(&cfg, &|_, _| {}).unwrap();
    assert_eq!(
        lib.to_toml(),
        std::fs::read_to_string(path).unwrap(),
        "regenerate with `xcell-sim characterize --catalog envelope --out cost-tables/library/xcell-envelope.toml`"
    );
    // It flies what it was asked: every trim within 0.05 m/s and 0.01 rad/s of its commands.
    for t in &lib.trims {
        assert!(
            (t.u - t.u_cmd).abs() < 0.05 && (t.v - t.v_cmd).abs() < 0.05,
            "{t:?}"
        );
        assert!((t.r - t.r_cmd).abs() < 0.01, "{t:?}");
    }
}

#[test]
fn same_seed_same_library_on_one_and_two_threads() {
    let cfg = CampaignConfig {
        runs: 3,
        seed: 9,
        ..Default::default()
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let a = one
        .install(|| characterize(&cfg, &|_, _| {}).unwrap())
        .to_toml();
    let b = two
        .install(|| characterize(&cfg, &|_, _| {}).unwrap())
        .to_toml();
    assert_eq!(a, b);
    let other = CampaignConfig { seed: 10, ..cfg };
    let c = two
        .install(|| characterize(&other, &|_, _| {}).unwrap())
        .to_toml();
    assert_ne!(a, c, "the seed must matter");
}

#[test]
fn characterized_library_keeps_the_catalogue_and_flies_its_commands() {
    let (_, lib) = committed();
    assert!(!lib.meta.provisional && lib.meta.complete);
    assert_eq!((lib.trims.len(), lib.maneuvers.len()), (20, 48));
    // The paper's sample ids keep their from/to.
    for (id, from, to) in automaton::catalog::PAPER_SAMPLE_MANEUVERS {
        let m = &lib.maneuvers[lib.maneuver_index(id).unwrap()];
        assert_eq!((m.from, m.to), (from, to), "maneuver {id}");
    }
    for t in &lib.trims {
        // The velocity control system flies its commands on average...
        assert!(
            (t.u - t.u_cmd).abs() < 0.05 && (t.v - t.v_cmd).abs() < 0.06,
            "trim {}: {t:?}",
            t.id
        );
        assert!((t.r - t.r_cmd).abs() < 0.01, "trim {}: {t:?}", t.id);
        // ...with deviations of centimetres per second under the campaign's disturbances.
        assert!(
            t.eps_u > 0.0 && t.eps_u < 0.2 && t.eps_v > 0.0 && t.eps_v < 0.2,
            "trim {}: {t:?}",
            t.id
        );
    }
    for m in &lib.maneuvers {
        assert!(
            m.duration > 0.0 && m.duration < 8.0,
            "maneuver {}: {m:?}",
            m.id
        );
    }
    // Physics, not numbers we chose: hover to 3 m/s travels forward, at more than half the
    // end speed on average (it accelerates the whole way), with little side motion.
    let m3 = &lib.maneuvers[lib.maneuver_index(3).unwrap()];
    assert!(
        m3.dx > 0.5 * 3.0 * m3.duration && m3.dx < 3.0 * m3.duration && m3.dy.abs() < 0.5,
        "{m3:?}"
    );
}
