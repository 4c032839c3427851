//! The walk as the node streams it: standing, the start, steps, the stop, standing again.
//! Continuity at every stage boundary, fixed soles, feasibility over the whole walk, and the
//! walker's state machine.

use re_gait::gait::evaluate::{Balance, CostSettings, record};
use re_gait::gait::motion::{Motion, Stage};
use re_gait::gait::plan::SampleScratch;
use re_gait::gait::walker::{CHECK_STEPS, WalkError, check_walk, shift_duration};
use re_gait::gait::{GaitContext, GaitPlan, GaitSample, KeyPoses, Setpoint, StandPose, Walker};
use re_gait::gait::{Phase, WalkState};
use re_gait::model::{Placement, Robot, Side};
use re_gait::params::Params;
use std::path::Path;
use std::sync::Arc;

fn plan() -> Arc<GaitPlan> {
    let params = Params::default();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/robo_erectus.urdf");
    let robot = Arc::new(Robot::from_urdf_file(path).expect("URDF"));
    let stand = StandPose::compute(&robot, &vec![0.0; robot.dof()], 0.03).expect("stand");
    let ctx = Arc::new(GaitContext::new(robot, stand).expect("context"));
    let spec = params.gait.spec();
    let key = KeyPoses::initial(&ctx, &spec).expect("initial key poses");
    Arc::new(GaitPlan::new(ctx, spec, key).expect("plan"))
}

fn settings() -> CostSettings {
    CostSettings {
        zmp_weight: 0.5,
        zmp_scale_m: 0.01,
        torque_scale_nm: 1.0,
        samples_per_step: 100,
        min_zmp_margin_m: 0.005,
        balance: Balance::Full,
    }
}

fn motion(plan: &Arc<GaitPlan>, steps: i64) -> Motion {
    let mut m = Motion::new(plan.clone(), 0.0, shift_duration(plan)).expect("start");
    m.stop_at(steps).expect("stop");
    m
}

#[test]
fn whole_walk_is_feasible() {
    let p = plan();
    let e = check_walk(&p, &settings(), CHECK_STEPS);
    assert!(e.feasible, "walk infeasible: {:?}", e.violations);
    assert!(e.min_margin_m > 0.005, "margin {}", e.min_margin_m);
    assert!(e.max_torque_nm < 2.94, "torque {}", e.max_torque_nm);
}

/// Every stage boundary: positions and velocities equal on both sides (the motion is C2; the
/// central-difference step inside `sample` is 0.5 ms, so velocities agree to ~1e-6 over 2e-6 s).
#[test]
fn continuous_across_every_stage() {
    let p = plan();
    let m = motion(&p, 3);
    let spec = *p.spec();
    let d = m.shift_s();
    let end = m.end_time().expect("planned stop");
    let mut cuts = vec![0.0, d, d + spec.single_support_s()];
    for n in 1..=3 {
        let toe = d + n as f64 * spec.step_period_s;
        cuts.push(toe);
        cuts.push(toe + spec.single_support_s());
    }
    cuts.push(end - d);
    cuts.push(end);
    let ctx = p.context();
    let mut s = SampleScratch::new(ctx);
    let n = ctx.robot.dof();
    let (mut a, mut b) = (GaitSample::new(n), GaitSample::new(n));
    let eps = 1e-6;
    for &t in &cuts {
        m.sample(t - eps, &mut a, &mut s).expect("sample before");
        m.sample(t + eps, &mut b, &mut s).expect("sample after");
        for j in 0..n {
            let dq = (a.q[j] - b.q[j]).abs();
            let tol_q = 2.0 * eps * (a.qd[j].abs() + b.qd[j].abs()) + 1e-9;
            assert!(dq <= tol_q, "t {t}: joint {j} jumps by {dq}");
            let dv = (a.qd[j] - b.qd[j]).abs();
            let tol_v = 2.0 * eps * (a.qdd[j].abs() + b.qdd[j].abs()) + 1e-4;
            assert!(dv <= tol_v, "t {t}: joint {j} velocity jumps by {dv}");
        }
        let db = (a.base.pose.pos - b.base.pose.pos).norm();
        assert!(db < 1e-5, "t {t}: base jumps {db}");
    }
}

/// The soles on the floor never move: each sole frame's world pose, at every sample where that
/// foot is in contact, equals its footprint.
#[test]
fn feet_in_contact_stay_put() {
    let p = plan();
    let m = motion(&p, 4);
    let end = m.end_time().expect("stop");
    let (_, recs) = record(&m, &settings(), 0.0, (end / 0.002) as usize, 0.002);
    let ctx = p.context();
    let mut ws = ctx.robot.workspace();
    let mut anchor: [Option<Placement>; 2] = [None, None];
    let mut worst: f64 = 0.0;
    for r in &recs {
        let smp = &r.sample;
        ctx.robot
            .forward_kinematics(&mut ws, &smp.base.pose, &smp.q);
        for side in Side::BOTH {
            let contact = smp.phase == Phase::DoubleStance || smp.stance == side;
            let pose = *ws.link_placement(ctx.feet.get(side).sole);
            if contact {
                match anchor[side as usize] {
                    Some(a) => worst = worst.max((a.pos - pose.pos).norm()),
                    None => anchor[side as usize] = Some(pose),
                }
            } else {
                anchor[side as usize] = None;
            }
            if contact {
                assert!(
                    pose.pos.z.abs() < 1e-6,
                    "sole off the floor in contact: {}",
                    pose.pos.z
                );
            }
        }
    }
    assert!(worst < 1e-3, "a sole in contact moved {worst} m");
}

#[test]
fn ends_in_the_stand_moved_forward() {
    let p = plan();
    let steps = 3;
    let m = motion(&p, steps);
    let end = m.end_time().expect("stop");
    assert_eq!(m.stage(end + 0.1), Stage::Stopped);
    let ctx = p.context();
    let mut s = SampleScratch::new(ctx);
    let mut smp = GaitSample::new(ctx.robot.dof());
    m.sample(end + 0.1, &mut smp, &mut s).expect("sample");
    for (j, (a, b)) in smp.q.iter().zip(&ctx.stand.q).enumerate() {
        assert!((a - b).abs() < 1e-9, "joint {j}: {a} vs stand {b}");
    }
    let dx = smp.base.pose.pos.x - ctx.stand.base.pos.x;
    let want = steps as f64 * p.spec().step_length_m;
    assert!((dx - want).abs() < 1e-9, "moved {dx}, want {want}");
}

#[test]
fn walker_states() {
    let p = plan();
    let ctx = p.context().clone();
    let mut w = Walker::standing(ctx.robot.clone(), ctx.stand.clone());
    assert_eq!(w.request_walk(true, 0.0), Err(WalkError::NoGait));
    let mut sp = Setpoint::new(ctx.robot.dof());
    w.sample(0.0, &mut sp);
    let stand_q = sp.positions.clone();
    // A gait built on another context (same robot) is accepted by name; apply and walk.
    w.apply(p.clone(), true, 1.0).expect("apply");
    assert_eq!(w.state(), WalkState::Walking);
    w.update(1.0);
    w.sample(1.0, &mut sp);
    assert_eq!(
        sp.positions, stand_q,
        "the walk starts exactly at the stand"
    );
    let mid = 1.0 + shift_duration(&p) + 0.2;
    w.update(mid);
    w.sample(mid, &mut sp);
    assert!(sp.positions != stand_q);
    assert_eq!(sp.phase, Phase::LeftStance);
    w.request_walk(false, mid).expect("stop");
    assert_eq!(w.state(), WalkState::Stopping);
    let mut t = mid;
    while w.state() != WalkState::Standing && t < mid + 20.0 {
        t += 0.01;
        w.update(t);
    }
    assert_eq!(w.state(), WalkState::Standing);
    w.sample(t, &mut sp);
    for (a, b) in sp.positions.iter().zip(&stand_q) {
        assert!((a - b).abs() < 1e-9);
    }
    // Every streamed setpoint of a walk stays within the URDF limits.
    w.request_walk(true, t).expect("walk again");
    let limits: Vec<_> = ctx.robot.joints().iter().map(|j| j.limits).collect();
    for k in 0..3000 {
        let tk = t + k as f64 * 0.002;
        w.update(tk);
        w.sample(tk, &mut sp);
        for (j, l) in limits.iter().enumerate() {
            assert!(sp.positions[j] >= l.lower && sp.positions[j] <= l.upper);
            assert!(sp.velocities[j].abs() <= l.velocity);
        }
        assert!(sp.margin > 0.0, "ZMP margin {} at {tk}", sp.margin);
    }
}
