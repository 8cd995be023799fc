//! The silhouette fit of the body pose against renders of known pose: the model Drosophila
//! (whose ellipsoids the template is, so that only the fit's own error remains) rendered
//! with its wings by the synthetic renderer into the three-camera rig, the fit started
//! several pixels and degrees away.

use haltere_digitize::body_fit::{BodyFitParams, BodySilhouettes};
use haltere_digitize::silhouette::Integral;
use haltere_digitize::synth::{Kinematics, ModelInsect, orthogonal_rig, render_masks};
use nalgebra::{Rotation3, Vector3};

/// Recovers the rendered pose from a start 3 deg off in axis and 2 voxels off in origin, at
/// four instants of the wingbeat (wings clear of the body and crossing its outline).
///
/// Tolerances: the rig has 100 px per wing length, 21.2 um per px, and the body is 2.37 mm
/// long, 112 px. The silhouette's edge is sampled at whole pixels (a pixel is in when half
/// its supersamples are), so an outline point is placed to within half a pixel; over the
/// hundreds of outline points of a view that averages down, and half a pixel is a bound on
/// the systematic part. Half a pixel at the head and tail tips, 56 px either side of the
/// origin, turns the axis by atan(0.5 / 56) = 0.5 deg, and moves the origin by half a pixel,
/// 10.6 um.
#[test]
fn body_pose_recovered_from_silhouettes() {
    let m = ModelInsect::drosophila();
    let kin = Kinematics::drosophila_hover();
    let pixel_m = m.wing_length_m / 100.0;
    let cams = orthogonal_rig(pixel_m, 0.25, 1280, 800).expect("rig");
    let ells = [m.head, m.thorax, m.abdomen];
    let b = m.body_frame();
    let axis: Vector3<f64> = b.column(0).into();
    // the synthetic world is z down, and the model flies level: zero roll about -z
    let up = -Vector3::z();
    let voxel_m = 2.0 * pixel_m;
    let period = 1.0 / kin.freq_hz;
    for q in 0..4 {
        let t = period * (0.05 + 0.25 * q as f64);
        let masks = render_masks(&m, &kin, &cams, None, 2, t);
        let sats: Vec<Integral> = masks.iter().map(Integral::new).collect();
        // start: axis turned 3 deg about a skew direction, origin 2 voxels off
        let tilt = Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(Vector3::new(0.3, 1.0, 0.6)),
            3f64.to_radians(),
        );
        let a0 = tilt * axis;
        let o0 = Vector3::new(1.2, -1.0, 1.1).normalize() * 2.0 * voxel_m;
        let s = BodySilhouettes::new(&cams, &sats, &ells, up, &o0, &a0, 16.0);
        let fit = s.fit(&o0, &a0, &BodyFitParams::for_voxel(voxel_m));
        let axis_err = fit.axis.angle(&axis).to_degrees();
        let origin_err = fit.origin_m.norm();
        println!(
            "t = {:.2} T: axis {axis_err:.3} deg, origin {:.2} um, rms {:.2} px (start {:.2} deg, {:.1} um)",
            t / period,
            origin_err * 1e6,
            fit.rms_px,
            a0.angle(&axis).to_degrees(),
            o0.norm() * 1e6
        );
        assert!(axis_err < 0.5, "axis off by {axis_err} deg at t = {t}");
        assert!(
            origin_err < 0.5 * pixel_m,
            "origin off by {} um at t = {t}",
            origin_err * 1e6
        );
    }
}
