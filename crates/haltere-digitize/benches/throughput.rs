//! Throughput of the measurement path: carving + segmentation + wing fits per frame, for
//! the synthetic Drosophila at the default voxel size (one pixel footprint, R/100), on a
//! one-thread and a two-thread rayon pool: frames one by one (full body search on each) and
//! as a sequence (body seeded from the frame before).

use criterion::{Criterion, criterion_group, criterion_main};
use haltere_digitize::pipeline::{DigitizeParams, digitize_frame, digitize_sequence};
use haltere_digitize::synth::{Kinematics, ModelInsect, orthogonal_rig, render_masks};

fn bench(c: &mut Criterion) {
    let m = ModelInsect::drosophila();
    let kin = Kinematics::drosophila_hover();
    let pixel_m = m.wing_length_m / 100.0;
    let cams = orthogonal_rig(pixel_m, 0.25, 1280, 800).expect("rig");
    let frames: Vec<_> = (0..8)
        .map(|i| render_masks(&m, &kin, &cams, None, 2, i as f64 * 4.0 / 7002.0))
        .collect();
    let p = DigitizeParams::for_model(&m, pixel_m);
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool");
        // The sequence path: body searched locally from the previous frame's pose (a full
        // search once per block of frames), body axis smoothed, mirror pitches resolved.
        c.bench_function(
            &format!("digitize sequence of 8 frames, {threads} thread(s)"),
            |b| {
                b.iter(|| {
                    pool.install(|| {
                        digitize_sequence(
                            &cams,
                            8,
                            7002.0 / 4.0,
                            &p,
                            35,
                            |i| Ok(frames[i].clone()),
                            &|| {},
                        )
                        .0
                        .len()
                    })
                })
            },
        );
        c.bench_function(&format!("digitize 8 frames, {threads} thread(s)"), |b| {
            b.iter(|| {
                pool.install(|| {
                    use rayon::prelude::*;
                    frames
                        .par_iter()
                        .enumerate()
                        .map(|(i, f)| digitize_frame(&cams, f, &p, i, 0.0, None).is_ok())
                        .count()
                })
            })
        });
    }
}

// criterion_group! generates an undocumented function.
#[allow(missing_docs)]
mod group {
    use super::*;
    criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
    }
}
criterion_main!(group::benches);
