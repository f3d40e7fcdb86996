//! Criterion benchmarks: one policy query, and a coarse robust table build.
use automaton::{GridSpec, Library, Policy, PolicySpec, SolverSettings};
use cost_tables::{defaults, solve};
use criterion::{criterion_group, criterion_main, Criterion};

fn benches(c: &mut Criterion) {
    let lib = Library::load(defaults::default_library_path()).unwrap();
    let grid = GridSpec::new(20.0, 0.5, 36, lib.trims.len(), 0.5, lib.max_speed_m_s());
    c.bench_function("build robust 20 m / 0.5 m / 36", |b| {
        b.iter(|| {
            solve(
                &lib,
                grid,
                PolicySpec::robust(),
                SolverSettings::default(),
                &mut |_, _| {},
            )
            .unwrap()
        })
    });
    let (t, _) = solve(
        &lib,
        grid,
        PolicySpec::robust(),
        SolverSettings::default(),
        &mut |_, _| {},
    )
    .unwrap();
    let policy = Policy::new(t, &lib, 0.01).unwrap();
    let mut i = 0u32;
    c.bench_function("policy query", |b| {
        b.iter(|| {
            i = i.wrapping_add(1);
            let d = (i % 200) as f64 * 0.1;
            policy.decide(d, (i % 360) as f64 * 0.0174 - 3.1, (i % 20) as usize)
        })
    });
}

criterion_group! { name = g; config = Criterion::default().sample_size(10); targets = benches }
criterion_main!(g);
