//! Trim and linearization cost per vehicle at the default discretisation.
#![allow(missing_docs)] // criterion_group! generates an undocumented public function

use criterion::{Criterion, criterion_group, criterion_main};
use haltere_flight::Vehicle;
use haltere_flight::average::{AverageSettings, Averager};
use haltere_flight::linearize::{StateSet, linearize};
use haltere_flight::trim::{TrimRequest, trim};

fn bench(c: &mut Criterion) {
    for name in ["drosophila-male", "calliphora"] {
        let v = Vehicle::load(name).expect("embedded vehicle");
        let avg = Averager::new(&v, AverageSettings::default()).expect("default settings");
        let req = TrimRequest::for_vehicle(&v, 0.0);
        c.bench_function(&format!("{name}: stroke average"), |b| {
            let inputs = v.nominal_inputs();
            b.iter(|| avg.load(&Default::default(), &inputs).expect("loads"))
        });
        c.bench_function(&format!("{name}: hover trim"), |b| {
            b.iter(|| trim(&avg, &req).expect("trims"))
        });
        c.bench_function(&format!("{name}: hover trim + full linearization"), |b| {
            b.iter(|| {
                let t = trim(&avg, &req).expect("trims");
                linearize(&avg, &t, StateSet::Full).expect("linearizes")
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
