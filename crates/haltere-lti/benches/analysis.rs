//! Speed of the full analysis of a 12-state model and of a 10,000-sample pole spread.

use criterion::{Criterion, criterion_main};
use faer::Mat;
use haltere_lti::StateSpace;
use haltere_lti::analysis::analyze;
use haltere_lti::uncertainty::{Matrix, Parameter, pole_spread};
use rand::{Rng, SeedableRng};

/// A seeded random stable 12-state, 4-input model (the size of a coupled 6-DOF rigid body
/// with rotor or flapping states).
fn model(n: usize, m: usize) -> StateSpace {
    let mut rng = rand::rngs::StdRng::seed_from_u64(12);
    let mut a = Mat::from_fn(n, n, |_, _| rng.random_range(-2.0..2.0));
    let shift = haltere_lti::modes::eigenvalues(&a).expect("converges")[0].re + 0.5;
    for i in 0..n {
        a[(i, i)] -= shift;
    }
    let b = Mat::from_fn(n, m, |_, _| rng.random_range(-1.0..1.0));
    StateSpace::new(
        a,
        b,
        (0..n).map(|i| format!("x{i}")).collect(),
        (0..m).map(|i| format!("u{i}")).collect(),
    )
    .expect("valid")
}

fn benches(c: &mut Criterion) {
    let ss12 = model(12, 4);
    c.bench_function("analyze 12 states x 4 inputs x 12 outputs", |b| {
        b.iter(|| analyze(ss12.clone()).expect("analysis"))
    });
    let hover = {
        let a = Mat::from_fn(4, 4, |i, j| {
            [
                [-12.33, 0.0, 0.0, -9.81],
                [0.0, -4.651, 0.0, 0.0],
                [547.0, 0.0, -33.26, 0.0],
                [0.0, 0.0, 1.0, 0.0],
            ][i][j]
        });
        let b = Mat::zeros(4, 1);
        StateSpace::new(
            a,
            b,
            vec!["u".into(), "w".into(), "q".into(), "theta".into()],
            vec!["d".into()],
        )
        .expect("valid")
    };
    // Table 3.5 standard deviations of Xu, Zw, Mu, Mq.
    let params = [
        ("u", "u", 4.0),
        ("w", "w", 9.1),
        ("q", "u", 3.6),
        ("q", "q", 4.6),
    ]
    .map(|(r, c, s)| Parameter::new(&hover, Matrix::A, r, c, s).expect("names"));
    let mut g = c.benchmark_group("pole spread");
    g.sample_size(20);
    g.bench_function("10000 samples, 4 states, 4 parameters", |b| {
        b.iter(|| pole_spread(&hover, &params, None, 10_000, 1).expect("runs"))
    });
    let params12: Vec<Parameter> = (0..12)
        .map(|i| {
            Parameter::new(
                &ss12,
                Matrix::A,
                &format!("x{i}"),
                &format!("x{}", (i + 1) % 12),
                5.0,
            )
            .expect("names")
        })
        .collect();
    g.bench_function("10000 samples, 12 states, 12 parameters", |b| {
        b.iter(|| pole_spread(&ss12, &params12, None, 10_000, 1).expect("runs"))
    });
    g.finish();
}

// criterion_group! defines an undocumented `pub fn analysis`.
#[allow(missing_docs)]
mod group {
    criterion::criterion_group!(analysis, super::benches);
}
criterion_main!(group::analysis);
