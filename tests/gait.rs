#![allow(clippy::needless_range_loop)] // parallel arrays indexed by joint read clearer with an index
//! Gait geometry: spline continuity, joint continuity across knots, steps and cycles, fixed
//! stance sole, swing clearance, apex and landing, and left/right mirror symmetry.

use proptest::prelude::*;
use re_gait::app::params::Params;
use re_gait::gait::spline::{PeriodicSpline, SplineError};
use re_gait::gait::{
    GaitContext, GaitPlan, GaitSample, KeyPoses, PoseSample, SampleScratch, StandPose,
};
use re_gait::model::{Placement, Robot, Side};
use std::sync::Arc;

fn urdf_path(params: &Params) -> String {
    let rel = match params.urdf.strip_prefix("embedded:") {
        _ if params.urdf.is_empty() => "urdf/robo_erectus.urdf".to_string(),
        Some(name) => format!("urdf/{name}.urdf"),
        None => params.urdf.clone(),
    };
    format!("{}/{}", env!("CARGO_MANIFEST_DIR"), rel)
}

fn build(params: &Params) -> GaitPlan {
    let robot = Arc::new(Robot::from_urdf_file(urdf_path(params)).expect("urdf loads"));
    let zeros = vec![0.0; robot.dof()];
    let roles = params.roles(&robot);
    let stand =
        StandPose::compute(&robot, &roles, &zeros, params.stand.pelvis_drop_m).expect("stand");
    let ctx = Arc::new(GaitContext::new(robot, &roles, stand).expect("context"));
    let spec = params.gait;
    let key = KeyPoses::initial(&ctx, &spec).expect("initial key poses");
    GaitPlan::new(ctx, spec, key).expect("plan")
}

fn presets() -> Vec<(&'static str, GaitPlan)> {
    vec![
        ("default", build(&Params::default())),
        ("paper", build(&Params::paper())),
    ]
}

fn sample(plan: &GaitPlan, t: f64) -> GaitSample {
    let mut s = SampleScratch::new(plan.context());
    let mut out = GaitSample::new(plan.context().robot.dof());
    plan.sample(t, &mut out, &mut s)
        .unwrap_or_else(|e| panic!("sample at t = {t}: {e}"));
    out
}

fn pose(plan: &GaitPlan, t: f64) -> Vec<f64> {
    let dof = plan.context().robot.dof();
    let mut out = PoseSample {
        q: vec![0.0; dof],
        base: Placement::identity(),
    };
    let mut tmp = vec![0.0; dof];
    plan.pose_at(t, &mut out, &mut tmp)
        .unwrap_or_else(|e| panic!("pose at t = {t}: {e}"));
    out.q
}

/// Every time within one cycle where the definition of the motion changes: the spline knots,
/// the step boundaries (toe-off), heel strike, and both ends of the swing blends; plus the
/// cycle wrap (t = 0 seen from t < 0, and t = 2T).
fn boundaries(plan: &GaitPlan) -> Vec<f64> {
    let spec = plan.spec();
    let ss = spec.single_support_s();
    let blend = spec.blend_ratio * ss;
    let k = spec.key_times();
    let mut v = Vec::new();
    for step in 0..2 {
        let o = step as f64 * spec.step_period_s;
        v.extend([o + k[0], o + k[1], o + k[2], o + blend, o + ss - blend]);
    }
    v.push(spec.cycle_s());
    v
}

fn rotation_angle(a: &nalgebra::Matrix3<f64>, b: &nalgebra::Matrix3<f64>) -> f64 {
    let r = a.transpose() * b;
    (((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0)).acos()
}

// ---------------------------------------------------------------------------------------------
// PeriodicSpline

fn spline_case() -> impl Strategy<Value = (Vec<f64>, f64, Vec<Vec<f64>>)> {
    (3usize..8, 1usize..4).prop_flat_map(|(n, c)| {
        (
            -1.0f64..1.0,
            prop::collection::vec(0.05f64..1.0, n + 1),
            prop::collection::vec(prop::collection::vec(-2.0f64..2.0, c), n),
        )
            .prop_map(|(t0, gaps, values)| {
                let mut knots = vec![t0];
                for g in &gaps[..gaps.len() - 2] {
                    let last = *knots.last().unwrap();
                    knots.push(last + g);
                }
                let period: f64 = gaps[..gaps.len() - 1].iter().sum();
                (knots, period, values)
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn spline_is_c2_periodic_and_interpolates((knots, period, values) in spline_case()) {
        let s = PeriodicSpline::new(&knots, &values, period).expect("valid spline");
        let n = knots.len();
        let channels = values[0].len();
        // Scales of the value and each derivative over a dense sampling of one period; the third
        // derivative is piecewise constant, bounded by 2 max|y''| / min h.
        let hmin = (0..n)
            .map(|i| if i + 1 < n { knots[i + 1] - knots[i] } else { knots[0] + period - knots[n - 1] })
            .fold(f64::INFINITY, f64::min);
        for c in 0..channels {
            let mut scale = [0.0f64; 3];
            for i in 0..2000 {
                let p = s.eval(knots[0] + period * i as f64 / 2000.0, c);
                scale[0] = scale[0].max(p.y.abs());
                scale[1] = scale[1].max(p.dy.abs());
                scale[2] = scale[2].max(p.ddy.abs());
            }
            let s3 = 2.0 * scale[2] / hmin;
            let eps = 1e-9;
            // Across a point: the change over 2 eps of the next derivative, plus rounding.
            let tol = [
                4.0 * eps * scale[1] + 1e-12 * (1.0 + scale[0]),
                4.0 * eps * scale[2] + 1e-10 * (1.0 + scale[1]),
                4.0 * eps * s3 + 1e-8 * (1.0 + scale[2]),
            ];
            for (k, &tk) in knots.iter().enumerate() {
                for shift in [0.0, period, -period, 3.0 * period] {
                    let t = tk + shift;
                    let a = s.eval(t - eps, c);
                    let b = s.eval(t + eps, c);
                    prop_assert!((a.y - b.y).abs() <= tol[0], "y jumps at knot {k}: {} vs {}", a.y, b.y);
                    prop_assert!((a.dy - b.dy).abs() <= tol[1], "y' jumps at knot {k}: {} vs {}", a.dy, b.dy);
                    prop_assert!((a.ddy - b.ddy).abs() <= tol[2], "y'' jumps at knot {k}: {} vs {}", a.ddy, b.ddy);
                    let at = s.eval(t, c);
                    prop_assert!((at.y - values[k][c]).abs() <= 1e-9 * (1.0 + scale[0]),
                        "misses knot {k} (t = {t}): {} vs {}", at.y, values[k][c]);
                }
            }
            // Periodicity at arbitrary times, and derivatives agreeing with differences.
            for i in 0..50 {
                let t = knots[0] + period * (i as f64 + 0.37) / 50.0;
                let a = s.eval(t, c);
                let b = s.eval(t + period, c);
                let m = s.eval(t - 7.0 * period, c);
                for other in [b, m] {
                    prop_assert!((a.y - other.y).abs() <= 1e-9 * (1.0 + scale[0]));
                    prop_assert!((a.dy - other.dy).abs() <= 1e-8 * (1.0 + scale[1]));
                    prop_assert!((a.ddy - other.ddy).abs() <= 1e-6 * (1.0 + scale[2]));
                }
                let h = 1e-5;
                let fd = (s.eval(t + h, c).y - s.eval(t - h, c).y) / (2.0 * h);
                prop_assert!((fd - a.dy).abs() <= h * h * s3 + 1e-6 * (1.0 + scale[1]) + 2.0 * h * s3,
                    "y' = {} but the difference is {}", a.dy, fd);
            }
        }
        // eval_all agrees with eval.
        let mut y = vec![0.0; channels];
        let mut dy = vec![0.0; channels];
        let mut ddy = vec![0.0; channels];
        s.eval_all(knots[0] + 0.3 * period, &mut y, Some(&mut dy), Some(&mut ddy));
        for c in 0..channels {
            let p = s.eval(knots[0] + 0.3 * period, c);
            prop_assert_eq!((y[c], dy[c], ddy[c]), (p.y, p.dy, p.ddy));
        }
    }
}

#[test]
fn spline_rejects_bad_knots() {
    let v = vec![vec![0.0], vec![1.0], vec![2.0]];
    let bad = |knots: &[f64], period: f64| PeriodicSpline::new(knots, &v, period);
    assert!(matches!(
        bad(&[0.0, 0.5, 0.5], 2.0),
        Err(SplineError::Knots { .. })
    ));
    assert!(matches!(
        bad(&[0.0, 0.7, 0.3], 2.0),
        Err(SplineError::Knots { .. })
    ));
    assert!(matches!(
        bad(&[1.0, 0.5, 0.7], 2.0),
        Err(SplineError::Knots { .. })
    ));
    // Knots spanning a whole period, and degenerate periods.
    assert!(matches!(
        bad(&[0.0, 0.5, 1.0], 1.0),
        Err(SplineError::Knots { .. })
    ));
    assert!(matches!(
        bad(&[0.0, 0.5, 1.0], 0.0),
        Err(SplineError::Knots { .. })
    ));
    assert!(matches!(
        bad(&[0.0, 0.5, 1.0], f64::NAN),
        Err(SplineError::Knots { .. })
    ));
    assert!(matches!(
        bad(&[0.0, f64::NAN, 1.0], 2.0),
        Err(SplineError::Knots { .. })
    ));
    // Too few knots, and value rows that do not match.
    assert!(PeriodicSpline::new(&[0.0, 1.0], &v[..2], 2.0).is_err());
    assert!(PeriodicSpline::new(&[0.0, 0.5, 1.0], &v[..2], 2.0).is_err());
    let ragged = vec![vec![0.0, 1.0], vec![1.0], vec![2.0, 0.0]];
    assert_eq!(
        PeriodicSpline::new(&[0.0, 0.5, 1.0], &ragged, 2.0),
        Err(SplineError::Channels {
            knot: 1,
            got: 1,
            expected: 2
        })
    );
    assert!(PeriodicSpline::new(&[0.0, 0.5, 1.0], &v, 2.0).is_ok());
}

// ---------------------------------------------------------------------------------------------
// The built gaits

/// Joint position, velocity and acceleration are continuous at every boundary. With
/// `eps = 1e-6` either side, a continuous quantity changes by about `2 eps` times its rate. The
/// velocities and accelerations of `sample` are central differences with `h = 5e-4` s of the
/// position map, whose inverse kinematics is solved to ~1e-12 rad: velocity noise ~1e-9 / h,
/// acceleration noise ~1e-10 / h^2 ~ 4e-4 rad/s^2. A jump `J` in the true velocity shows as a
/// change of `J eps / h = 2e-3 J` in the differenced velocity, so the velocity tolerance (1e-6
/// plus the rate term) catches jumps above ~1e-3 rad/s. The differenced acceleration smooths a
/// jump the same way, so it only sees `4e-3 J`; the acceleration check (1e-2 of the joint's
/// acceleration scale) guards against gross discontinuities, and
/// `one_sided_accelerations_agree` below looks at accelerations at the position level.
#[test]
fn joints_continuous_at_knots_steps_and_cycle() {
    for (name, plan) in presets() {
        let dof = plan.context().robot.dof();
        let cycle = plan.spec().cycle_s();
        // Per-joint scales over a cycle.
        let mut sv = vec![0.0f64; dof];
        let mut sa = vec![0.0f64; dof];
        for i in 0..400 {
            let s = sample(&plan, cycle * i as f64 / 400.0);
            for j in 0..dof {
                sv[j] = sv[j].max(s.qd[j].abs());
                sa[j] = sa[j].max(s.qdd[j].abs());
            }
        }
        let eps = 1e-6;
        let mut worst = [0.0f64; 3];
        for b in boundaries(&plan) {
            for t in [b, b - cycle, b + cycle] {
                let a = sample(&plan, t - eps);
                let c = sample(&plan, t + eps);
                for j in 0..dof {
                    let dq = (a.q[j] - c.q[j]).abs();
                    let dv = (a.qd[j] - c.qd[j]).abs();
                    let da = (a.qdd[j] - c.qdd[j]).abs();
                    let tq = 2.0 * eps * sv[j] * 1.5 + 1e-9;
                    let tv = 2.0 * eps * sa[j] * 1.5 + 1e-6;
                    let ta = 1e-2 * sa[j].max(1.0);
                    worst[0] = worst[0].max(dq / tq);
                    worst[1] = worst[1].max(dv / tv);
                    worst[2] = worst[2].max(da / ta);
                    assert!(
                        dq <= tq,
                        "{name}: q[{j}] jumps at t = {t}: {} vs {}",
                        a.q[j],
                        c.q[j]
                    );
                    assert!(
                        dv <= tv,
                        "{name}: qd[{j}] jumps at t = {t}: {} vs {}",
                        a.qd[j],
                        c.qd[j]
                    );
                    assert!(
                        da <= ta,
                        "{name}: qdd[{j}] jumps at t = {t}: {} vs {}",
                        a.qdd[j],
                        c.qdd[j]
                    );
                }
            }
        }
        // Periodic joints: the cycle repeats exactly in joint space.
        for i in 0..40 {
            let t = cycle * (i as f64 + 0.5) / 40.0;
            let a = sample(&plan, t);
            let b = sample(&plan, t + cycle);
            for j in 0..dof {
                assert!(
                    (a.q[j] - b.q[j]).abs() < 1e-8,
                    "{name}: q[{j}] not periodic at {t}"
                );
                assert!(
                    (a.qd[j] - b.qd[j]).abs() < 1e-5,
                    "{name}: qd[{j}] not periodic at {t}"
                );
            }
        }
        eprintln!(
            "{name}: worst ratio to tolerance q {:.3} qd {:.3} qdd {:.3}",
            worst[0], worst[1], worst[2]
        );
    }
}

/// Accelerations at the position level: at each boundary, second-order one-sided differences
/// from the left and from the right (step d) estimate q'' with error ~ (11/12) d^2 q''''; a jump
/// in acceleration appears in full. Tolerance 5e-2 of the joint's acceleration scale.
#[test]
fn one_sided_accelerations_agree() {
    for (name, plan) in presets() {
        let dof = plan.context().robot.dof();
        let cycle = plan.spec().cycle_s();
        let mut sa = vec![0.0f64; dof];
        for i in 0..400 {
            let s = sample(&plan, cycle * i as f64 / 400.0);
            for j in 0..dof {
                sa[j] = sa[j].max(s.qdd[j].abs());
            }
        }
        let d = 2e-3;
        let mut worst = 0.0f64;
        for b in boundaries(&plan) {
            let p = |k: f64| pose(&plan, b + k * d);
            let (l0, l1, l2, l3) = (p(0.0), p(-1.0), p(-2.0), p(-3.0));
            let (r1, r2, r3) = (p(1.0), p(2.0), p(3.0));
            for j in 0..dof {
                let left = (2.0 * l0[j] - 5.0 * l1[j] + 4.0 * l2[j] - l3[j]) / (d * d);
                let right = (2.0 * l0[j] - 5.0 * r1[j] + 4.0 * r2[j] - r3[j]) / (d * d);
                let tol = 5e-2 * sa[j].max(1.0);
                worst = worst.max((left - right).abs() / tol);
                assert!(
                    (left - right).abs() <= tol,
                    "{name}: q''[{j}] at t = {b}: from the left {left}, from the right {right}"
                );
            }
        }
        eprintln!("{name}: worst one-sided acceleration mismatch / tolerance {worst:.3}");
    }
}

#[test]
fn stance_sole_fixed_swing_clear_apex_and_landing() {
    for (name, plan) in presets() {
        let ctx = plan.context().clone();
        let robot = &ctx.robot;
        let spec = *plan.spec();
        let ss = spec.single_support_s();
        let mut ws = robot.workspace();
        let mut worst_stance = 0.0f64;
        let mut lowest = f64::INFINITY;
        let n = 1200;
        for i in 0..=n {
            let t = spec.cycle_s() * i as f64 / n as f64;
            let s = sample(&plan, t);
            robot.forward_kinematics(&mut ws, &s.base.pose, &s.q);
            let (step, stance, tau) = plan.step_at(t);
            let mut fixed = vec![(stance, ctx.footprint(stance, step, &spec))];
            if tau >= ss {
                fixed.push((
                    stance.other(),
                    ctx.footprint(stance.other(), step + 1, &spec),
                ));
            } else {
                let low = ctx
                    .feet
                    .get(stance.other())
                    .corners_world(&ws)
                    .iter()
                    .map(|c| c.z)
                    .fold(f64::INFINITY, f64::min);
                lowest = lowest.min(low);
                assert!(
                    low >= -1e-9,
                    "{name}: swing sole {low} m below the floor at t = {t}"
                );
            }
            for (side, print) in fixed {
                let sole = ws.link_placement(ctx.feet.get(side).sole);
                let dp = (sole.pos - print.pos).norm();
                let da = rotation_angle(&sole.rot, &print.rot);
                worst_stance = worst_stance.max(dp);
                // The landed foot starts double support `landing_clearance_m` (1 mm) above its
                // footprint and is set down from there: at most that far, up to rounding.
                let allowed = spec.landing_clearance_m.max(1e-3) + 1e-12;
                assert!(
                    dp <= allowed,
                    "{name}: {side:?} sole moved {dp} m at t = {t}"
                );
                assert!(
                    da < 1e-3,
                    "{name}: {side:?} sole turned {da} rad at t = {t}"
                );
            }
        }
        // Apex and landing, both steps.
        let k = spec.key_times();
        for step in 0..2i64 {
            let o = step as f64 * spec.step_period_s;
            let (_, stance, _) = plan.step_at(o + 1e-9);
            let swing = stance.other();
            let s = sample(&plan, o + k[1]);
            robot.forward_kinematics(&mut ws, &s.base.pose, &s.q);
            let z = ws.link_placement(ctx.feet.get(swing).sole).pos.z;
            assert!(
                (z - spec.step_height_m).abs() < 1e-6,
                "{name}: step {step}: apex sole height {z}, expected {}",
                spec.step_height_m
            );
            let s = sample(&plan, o + k[2]);
            robot.forward_kinematics(&mut ws, &s.base.pose, &s.q);
            let sole = ws.link_placement(ctx.feet.get(swing).sole);
            let print = ctx.footprint(swing, step + 1, &spec);
            // The sole arrives at its landing clearance above the footprint (set down in double
            // support).
            assert!(
                (sole.pos.x - print.pos.x).abs() < 1e-6
                    && (sole.pos.z - spec.landing_clearance_m).abs() < 1e-6,
                "{name}: step {step}: heel strike at x {} z {}, footprint x {} (clearance {})",
                sole.pos.x,
                sole.pos.z,
                print.pos.x,
                spec.landing_clearance_m
            );
            // One step length from where it lifted off.
            let lift = ctx.footprint(swing, step - 1, &spec);
            assert!((print.pos.x - lift.pos.x - 2.0 * spec.step_length_m).abs() < 1e-12);
        }
        eprintln!(
            "{name}: stance sole worst drift {worst_stance:e} m, lowest swing corner {lowest:e} m"
        );
    }
}

#[test]
fn second_step_mirrors_the_first() {
    for (name, plan) in presets() {
        let ctx = plan.context();
        let t_step = plan.spec().step_period_s;
        let mut worst = 0.0f64;
        for i in 0..200 {
            let t = t_step * i as f64 / 200.0;
            let a = sample(&plan, t);
            let b = sample(&plan, t + t_step);
            let m = ctx.mirror.mirrored(&a.q);
            for j in 0..m.len() {
                worst = worst.max((m[j] - b.q[j]).abs());
                assert!(
                    (m[j] - b.q[j]).abs() < 1e-7,
                    "{name}: joint {j} at t = {t}: mirror {} vs next step {}",
                    m[j],
                    b.q[j]
                );
            }
            // The mirror map is an involution.
            assert_eq!(ctx.mirror.mirrored(&m), a.q);
        }
        eprintln!("{name}: worst mirror mismatch {worst:e} rad");
    }
}

#[test]
fn phases_follow_the_timing() {
    for (name, plan) in presets() {
        let spec = *plan.spec();
        let ss = spec.single_support_s();
        let s = sample(&plan, 0.5 * ss);
        assert_eq!(s.stance, Side::Left, "{name}");
        let s = sample(&plan, spec.step_period_s + 0.5 * ss);
        assert_eq!(s.stance, Side::Right, "{name}");
        let s = sample(&plan, ss + 0.5 * (spec.step_period_s - ss));
        assert_eq!(s.phase, re_gait::gait::Phase::DoubleStance, "{name}");
    }
}
