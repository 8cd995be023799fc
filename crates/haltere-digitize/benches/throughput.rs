//! Throughput of the measurement path, carving + segmentation + wing fits, in frames per
//! second (criterion's element rate: one element is one frame of three 1280 x 800 views).
//! A 64-frame sequence of the synthetic Drosophila at the camera's 7002 frames/s, digitized
//! as `haltere digitize` does it (body estimated on every second frame and smoothed, wing
//! plates refined against the silhouettes, mirror pitches resolved by continuity), at the
//! default voxel (two pixel footprints) and at one pixel footprint, on one- and
//! two-thread rayon pools. Also single frames on their own (full body search on each).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use haltere_digitize::pipeline::{
    DEFAULT_VOXEL_PIXELS, DigitizeParams, digitize_frame, digitize_sequence,
};
use haltere_digitize::synth::{Kinematics, ModelInsect, orthogonal_rig, render_masks};

/// Frames per sequence: a chunk of the digitizer (64 frames) and a wingbeat and a half.
const FRAMES: usize = 64;

fn bench(c: &mut Criterion) {
    let m = ModelInsect::drosophila();
    let kin = Kinematics::drosophila_hover();
    let fps = 7002.0;
    let pixel_m = m.wing_length_m / 100.0;
    let cams = orthogonal_rig(pixel_m, 0.25, 1280, 800).expect("rig");
    let frames: Vec<_> = (0..FRAMES)
        .map(|i| render_masks(&m, &kin, &cams, None, 2, i as f64 / fps))
        .collect();
    let mut g = c.benchmark_group("digitize");
    g.sample_size(10);
    g.throughput(Throughput::Elements(FRAMES as u64));
    for voxel_px in [DEFAULT_VOXEL_PIXELS, 1.0] {
        let p = DigitizeParams::for_model(&m, voxel_px * pixel_m);
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("thread pool");
            g.bench_function(
                format!("sequence of {FRAMES} frames, {voxel_px} px voxels, {threads} thread(s)"),
                |b| {
                    b.iter(|| {
                        pool.install(|| {
                            digitize_sequence(
                                &cams,
                                FRAMES,
                                fps,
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
        }
    }
    // single frames with the full body search each (the path of a frame digitized alone)
    let p = DigitizeParams::for_model(&m, DEFAULT_VOXEL_PIXELS * pixel_m);
    g.throughput(Throughput::Elements(8));
    g.bench_function("8 single frames, default voxels, 1 thread", |b| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("thread pool");
        b.iter(|| {
            pool.install(|| {
                frames
                    .iter()
                    .step_by(8)
                    .enumerate()
                    .filter(|(i, f)| digitize_frame(&cams, f, &p, *i, 0.0, None).is_ok())
                    .count()
            })
        })
    });
    g.finish();
}

// criterion_group! generates an undocumented function.
#[allow(missing_docs)]
mod group {
    use super::*;
    criterion_group!(benches, bench);
}
criterion_main!(group::benches);
