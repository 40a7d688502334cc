//! SH core benchmarks (issue: foundation): the 16 basis values of one direction, the paper's
//! 10,000-sample table, one Monte Carlo projection, and a 4-band rotation.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use prtref::sh::basis;
use prtref::sh::lights::Light;
use prtref::sh::rotate::{self, ShRotation};
use prtref::sh::{DEFAULT_SEED, PAPER_SAMPLES, SampleSet, ShTable};

fn bench(c: &mut Criterion) {
    let d = basis::normalize([0.3, -0.5, 0.81]).unwrap();
    c.bench_function("basis/16 values (fast path, l <= 3)", |b| b.iter(|| basis::eval_l3(black_box(d))));
    let mut out = [0.0; 16];
    c.bench_function("basis/16 values (general recurrence)", |b| {
        b.iter(|| basis::eval_unit(4, black_box(d), &mut out))
    });
    c.bench_function("table/10,000 samples x 16", |b| {
        b.iter(|| ShTable::new(SampleSet::stratified(black_box(PAPER_SAMPLES), DEFAULT_SEED), 4))
    });
    let table = ShTable::new(SampleSet::stratified(PAPER_SAMPLES, DEFAULT_SEED), 4);
    let light = Light::parse("cone:0.3,0.4,0.8,10").unwrap();
    c.bench_function("project/cone, 10,000 samples, 4 bands (Monte Carlo)", |b| {
        b.iter(|| light.project_mc(black_box(&table)).unwrap())
    });
    c.bench_function("project/cone, 4 bands (closed form)", |b| b.iter(|| black_box(&light).closed_form(4)));
    let r = rotate::axis_angle(basis::normalize([1.0, 2.0, 3.0]).unwrap(), 0.7);
    let coeffs = light.closed_form(4).unwrap();
    c.bench_function("rotate/build 4-band rotation", |b| b.iter(|| ShRotation::new(4, black_box(r))));
    let rot = ShRotation::new(4, r);
    c.bench_function("rotate/apply 4-band rotation", |b| b.iter(|| rot.apply(black_box(&coeffs))));
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = bench
}
criterion_main!(benches);
