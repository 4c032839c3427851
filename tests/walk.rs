//! The walk as the node streams it: standing, the start, steps, the stop, standing again.
//! Continuity at every stage boundary, fixed soles, feasibility over the whole walk, and the
//! walker's state machine.

use re_gait::app::params::Params;
use re_gait::gait::evaluate::{CostSettings, record};
use re_gait::gait::walk::{Stage, Walk};
use re_gait::gait::walker::{
    CHECK_STEPS, GIVE_STEP_S, TickSamples, WalkError, check_walk, shift_duration,
};
use re_gait::gait::{GaitContext, GaitPlan, GaitSample, KeyPoses, Setpoint, StandPose, Walker};
use re_gait::gait::{Phase, WalkState};
use re_gait::gait::{SET_DOWN_RATIO, SampleScratch};
use re_gait::model::{Placement, Robot, RobotRoles, Side};
use std::path::Path;
use std::sync::Arc;

fn plan() -> Arc<GaitPlan> {
    let params = Params::default();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/robo_erectus.urdf");
    let robot = Arc::new(Robot::from_urdf_file(path).expect("URDF"));
    let roles = RobotRoles::default();
    let stand = StandPose::compute(&robot, &roles, &vec![0.0; robot.dof()], 0.03).expect("stand");
    let ctx = Arc::new(GaitContext::new(robot, &roles, stand).expect("context"));
    let spec = params.gait;
    let key = KeyPoses::initial(&ctx, &spec).expect("initial key poses");
    Arc::new(GaitPlan::new(ctx, spec, key).expect("plan"))
}

/// The product's cost settings (the params' defaults, the servo model among them).
fn settings() -> CostSettings {
    CostSettings::default()
}

fn motion(plan: &Arc<GaitPlan>, steps: i64) -> Walk {
    let mut m = Walk::new(plan.clone(), 0.0, shift_duration(plan)).expect("start");
    m.stop_at(steps).expect("stop");
    m
}

/// The start guess (unoptimised) walked from the stand and back: every bound holds but the
/// torque limit, which the guess is not built to keep (at the end of double support, the knee of
/// the leg that has just taken the whole load carries about 3.3 N m of the servo's 2.94: the
/// optimiser's first job; an optimised gait's whole walk is checked in tests/optimize.rs).
#[test]
fn whole_walk_keeps_every_bound_but_torque() {
    let p = plan();
    let e = check_walk(&p, &settings(), CHECK_STEPS);
    let v = e.violations;
    assert_eq!(v.ik_failures, 0, "{v:?}");
    for (name, x) in [
        ("joint position", v.joint_position_rad),
        ("joint velocity", v.joint_velocity_rad_s),
        ("ZMP margin", v.zmp_m),
        ("swing below the floor", v.swing_below_floor_m),
        ("feet overlap", v.feet_overlap_m),
        ("pulling force", v.pulling_force_n),
        ("pelvis tilt", v.pelvis_tilt_rad),
    ] {
        assert_eq!(x, 0.0, "{name} violated: {v:?}");
    }
    assert!(e.min_margin_m > 0.005, "margin {}", e.min_margin_m);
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

/// The soles on the floor never move: each sole frame's world position, at every sample where that
/// foot is in contact, stays on its footprint (a landed sole is still being set down from its
/// landing clearance early in double support: there its height is between 0 and the clearance).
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
                    Some(a) => worst = worst.max((a.pos - pose.pos).xy().norm()),
                    None => anchor[side as usize] = Some(pose),
                }
            } else {
                anchor[side as usize] = None;
            }
            let clearance = p.spec().landing_clearance_m;
            if contact {
                assert!(
                    pose.pos.z > -1e-6 && pose.pos.z < clearance + 1e-6,
                    "sole in contact at height {} (clearance {clearance})",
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
    let mut w = Walker::standing(ctx.robot.clone(), &RobotRoles::default(), ctx.stand.clone());
    assert_eq!(w.request_walk(true, 0.0), Err(WalkError::NoGait));
    let mut sp = Setpoint::new(ctx.robot.dof());
    assert!(w.sample(0.0, &mut sp), "a setpoint");
    let stand_q = sp.positions.clone();
    // A gait built on another context (same robot) is accepted by name; apply and walk.
    w.apply(p.clone(), true, 1.0).expect("apply");
    assert_eq!(w.state(), WalkState::Walking);
    w.update(1.0).expect("update");
    assert!(w.sample(1.0, &mut sp), "a setpoint");
    assert_eq!(
        sp.positions, stand_q,
        "the walk starts exactly at the stand"
    );
    let mid = 1.0 + shift_duration(&p) + 0.2;
    w.update(mid).expect("update");
    assert!(w.sample(mid, &mut sp), "a setpoint");
    assert!(sp.positions != stand_q);
    assert_eq!(sp.phase, Phase::LeftStance);
    w.request_walk(false, mid).expect("stop");
    assert_eq!(w.state(), WalkState::Stopping);
    let mut t = mid;
    while w.state() != WalkState::Standing && t < mid + 20.0 {
        t += 0.01;
        w.update(t).expect("update");
    }
    assert_eq!(w.state(), WalkState::Standing);
    assert!(w.sample(t, &mut sp), "a setpoint");
    for (a, b) in sp.positions.iter().zip(&stand_q) {
        assert!((a - b).abs() < 1e-9);
    }
    // Every streamed setpoint of a walk stays within the URDF limits.
    w.request_walk(true, t).expect("walk again");
    let limits: Vec<_> = ctx.robot.joints().iter().map(|j| j.limits).collect();
    for k in 0..3000 {
        let tk = t + k as f64 * 0.002;
        w.update(tk).expect("update");
        assert!(w.sample(tk, &mut sp), "a setpoint");
        for (j, l) in limits.iter().enumerate() {
            assert!(sp.positions[j] >= l.lower && sp.positions[j] <= l.upper);
            assert!(sp.velocities[j].abs() <= l.velocity);
        }
        assert!(sp.margin > 0.0, "ZMP margin {} at {tk}", sp.margin);
    }
}

/// The swing sole arrives at its landing clearance and is set down on its footprint within the
/// first `SET_DOWN_RATIO` of double support, its height falling monotonically; then it stays on
/// the floor until it lifts off again.
#[test]
fn landing_sole_is_set_down_early_in_double_support() {
    let p = plan();
    let spec = *p.spec();
    assert!(
        spec.landing_clearance_m > 0.0,
        "the default gait lands with a clearance"
    );
    let m = motion(&p, 4);
    let ctx = p.context();
    let mut s = SampleScratch::new(ctx);
    let mut smp = GaitSample::new(ctx.robot.dof());
    let mut ws = ctx.robot.workspace();
    let ds = spec.step_period_s - spec.single_support_s();
    let mut height = |t: f64, side: Side| {
        m.sample(t, &mut smp, &mut s).expect("sample");
        ctx.robot
            .forward_kinematics(&mut ws, &smp.base.pose, &smp.q);
        ws.link_placement(ctx.feet.get(side).sole).pos.z
    };
    // Steps 1 to 3 are regular (step 0 starts, step 4 stops); step n's stance is left when even.
    for n in 1..=3_i64 {
        let landing = if n % 2 == 0 { Side::Right } else { Side::Left };
        let t_land = m.shift_s() + n as f64 * spec.step_period_s + spec.single_support_s();
        let at_landing = height(t_land - 1e-9, landing);
        assert!(
            (at_landing - spec.landing_clearance_m).abs() < 1e-6,
            "step {n}: the sole lands at {at_landing} m, not the clearance"
        );
        let mut last = at_landing;
        for k in 1..=30 {
            let t = t_land + k as f64 / 30.0 * SET_DOWN_RATIO * ds;
            let z = height(t, landing);
            assert!(
                z <= last + 1e-9,
                "step {n}: the sole rises while set down ({last} -> {z})"
            );
            last = z;
        }
        assert!(
            last.abs() < 1e-6,
            "step {n}: the sole is still {last} m up after set-down"
        );
        let z = height(t_land + 0.9 * ds, landing);
        assert!(
            z.abs() < 1e-6,
            "step {n}: the sole left the floor in double support: {z}"
        );
    }
}

/// The joint torques stay continuous through every phase change: at lift-off the leaving foot is
/// already unloaded and at touchdown the landing foot starts unloaded (the weighted split of the
/// contact wrench). With the plain minimum-norm split the hip roll torque jumped by about 1.9 N m
/// in 1 ms at every lift-off; here the largest change in 1 ms anywhere in the walk stays below 5 %
/// of the servo's stall torque.
#[test]
fn torques_are_continuous_through_phase_changes() {
    let p = plan();
    let m = motion(&p, 4);
    let end = m.end_time().expect("stop");
    let dt = 0.001;
    let (_, recs) = record(&m, &settings(), 0.0, (end / dt) as usize, dt);
    let effort = p.context().robot.joints()[0].limits.effort;
    let mut worst = (0.0, 0.0, 0);
    for w in recs.windows(2) {
        for j in 0..w[0].tau.len() {
            let d = (w[1].tau[j] - w[0].tau[j]).abs();
            if d > worst.0 {
                worst = (d, w[0].sample.t, j);
            }
        }
    }
    assert!(
        worst.0 < 0.05 * effort,
        "joint {} torque changes by {:.3} N m in 1 ms at t = {:.3} s",
        worst.2,
        worst.0,
        worst.1
    );
}

/// The streaming tick of the walks below, s.
const TICK_S: f64 = 0.001;

/// Stream `w` (walking) tick by tick from `t0` as the servo loop does: update, then sample into
/// `sp` and hand it to `each`; ask to stop at the first tick after `stop_at`, and go on until the
/// walker stands again (within 30 s, or the test fails). Returns the time it stood.
fn walk_at_1_khz(
    w: &mut Walker,
    t0: f64,
    stop_at: f64,
    sp: &mut Setpoint,
    mut each: impl FnMut(f64, &Setpoint),
) -> f64 {
    let mut t = t0;
    let mut stopped = false;
    while t < 30.0 {
        t += TICK_S;
        w.update(t).expect("update");
        if !stopped && t > stop_at {
            w.request_walk(false, t).expect("stop");
            stopped = true;
        }
        assert!(w.sample(t, sp), "a setpoint at {t}");
        each(t, sp);
        if stopped && w.state() == WalkState::Standing {
            break;
        }
    }
    assert_eq!(w.state(), WalkState::Standing, "the walk did not end");
    t
}

/// With the servo model the walker streams commands, not bare angles: standing, each joint is
/// commanded past the stand pose by the servo's give under the stand's load (the knees carry the
/// weight on bent legs, so theirs is clearly non-zero, and below the servo's band), and the
/// commands stay continuous at 1 kHz from the stand through a walk and back (no jump where
/// the stand's static load meets the walk's).
#[test]
fn walker_streams_servo_commands_continuously() {
    let p = plan();
    let ctx = p.context().clone();
    let mut w = Walker::standing(ctx.robot.clone(), &RobotRoles::default(), ctx.stand.clone());
    w.set_settings(settings());
    let mut sp = Setpoint::new(ctx.robot.dof());
    assert!(w.sample(0.0, &mut sp), "a setpoint");
    let give: Vec<f64> = sp
        .positions
        .iter()
        .zip(&ctx.stand.q)
        .map(|(c, q)| c - q)
        .collect();
    let servo = settings().servo();
    let knee = ctx
        .robot
        .joints()
        .iter()
        .position(|j| j.name == "left_knee")
        .expect("left_knee");
    let effort = ctx.robot.joints()[knee].limits.effort;
    assert!(
        give[knee].abs() > 0.05 * servo.stall_error_rad,
        "the loaded knee is commanded {} rad past the stand: no give",
        give[knee]
    );
    // |tau| <= effort, so the give e_stall tau / effort never exceeds the band e_stall.
    assert!(
        give[knee].abs() < servo.stall_error_rad,
        "the knee's give {} rad exceeds the servo's band",
        give[knee]
    );
    assert!(effort > 0.0);
    w.apply(p.clone(), true, 1.0).expect("apply");
    let mut last = sp.positions.clone();
    let mut worst: f64 = 0.0;
    let limits: Vec<_> = ctx.robot.joints().iter().map(|j| j.limits).collect();
    let stop_at = 1.0 + shift_duration(&p) + 3.0 * p.spec().step_period_s;
    let t = walk_at_1_khz(&mut w, 1.0, stop_at, &mut sp, |t, sp| {
        for (j, l) in limits.iter().enumerate() {
            worst = worst.max((sp.positions[j] - last[j]).abs());
            assert!(
                sp.positions[j] >= l.lower && sp.positions[j] <= l.upper,
                "command {} of joint {j} outside the limits at {t}",
                sp.positions[j]
            );
        }
        last.copy_from_slice(&sp.positions);
    });
    assert!(
        worst < 0.01,
        "a command jumps by {worst} rad in 1 ms (the servo band is {} rad)",
        servo.stall_error_rad
    );
    assert!(w.sample(t + 1.0, &mut sp), "a setpoint");
    let stand_cmd: Vec<f64> = ctx.stand.q.iter().zip(&give).map(|(q, g)| q + g).collect();
    for (j, (a, b)) in sp.positions.iter().zip(&stand_cmd).enumerate() {
        assert!(
            (a - b).abs() < 1e-9,
            "joint {j}: stand command {a} after the walk, {b} before"
        );
    }
}

/// A gait of the same robot whose start is impossible: its apex pose stands on a straight left
/// leg (hip pitch, knee and ankle pitch at zero), which lifts the pelvis by the stand's 30 mm knee
/// bend, tipped sideways at the ankle by 0.4 rad so that the right hip rises further: the right
/// sole cannot reach the floor beside the left one.
fn unstartable(p: &Arc<GaitPlan>) -> Arc<GaitPlan> {
    let ctx = p.context().clone();
    let mut key = p.key_poses().clone();
    let joint = |name: &str| {
        ctx.robot
            .joints()
            .iter()
            .position(|j| j.name == name)
            .expect(name)
    };
    for name in ["left_hip_pitch", "left_knee", "left_ankle_pitch"] {
        key.poses[1][joint(name)] = 0.0;
    }
    key.poses[1][joint("left_ankle_roll")] = 0.4;
    let bad = Arc::new(GaitPlan::new(ctx, *p.spec(), key).expect("a plan"));
    assert!(
        Walk::new(bad.clone(), 0.0, shift_duration(&bad)).is_err(),
        "the test's gait was meant to be unstartable"
    );
    bad
}

/// Applying a gait the walker cannot start changes nothing: standing, the gait stays what it was
/// (none here) and the walker stands; walking, the walk goes on with its gait, no stop pending,
/// no gait waiting to be switched to.
#[test]
fn a_gait_that_cannot_start_is_refused_and_changes_nothing() {
    let p = plan();
    let bad = unstartable(&p);
    let ctx = p.context().clone();
    let mut w = Walker::standing(ctx.robot.clone(), &RobotRoles::default(), ctx.stand.clone());
    let e = w.apply(bad.clone(), true, 0.0).expect_err("cannot start");
    assert!(matches!(e, WalkError::Infeasible(_)), "{e:?}");
    assert!(w.gait().is_none(), "the refused gait was kept");
    assert_eq!(w.state(), WalkState::Standing);
    // Walking with a good gait, the bad one is refused at once and the walk goes on.
    w.apply(p.clone(), true, 0.0).expect("apply");
    let e = w.apply(bad, true, 0.5).expect_err("cannot start");
    assert!(matches!(e, WalkError::Infeasible(_)), "{e:?}");
    assert_eq!(w.state(), WalkState::Walking, "a stop was left pending");
    let mut t = 0.5;
    while t < 10.0 {
        t += 0.01;
        w.update(t).expect("the walk goes on");
        assert_eq!(w.state(), WalkState::Walking, "at {t}");
    }
    assert!(Arc::ptr_eq(w.gait().expect("a gait"), &p));
}

/// The servo stream's rate guard (src/node/guard.rs) lets a command move by at most its joint's
/// URDF velocity limit per tick. A whole walk of the start gait, servo give included (its rate
/// adds to the plan's), stays inside that at 1 kHz, so the guard never trips on a walk that was
/// checked; the worst joint uses less than 90 % of its limit.
#[test]
fn commands_change_per_tick_within_the_velocity_limits() {
    let p = plan();
    let ctx = p.context().clone();
    let mut w = Walker::standing(ctx.robot.clone(), &RobotRoles::default(), ctx.stand.clone());
    w.set_settings(settings());
    let mut sp = Setpoint::new(ctx.robot.dof());
    assert!(w.sample(0.0, &mut sp), "a setpoint");
    w.apply(p.clone(), true, 0.0).expect("apply");
    let limits: Vec<_> = ctx.robot.joints().iter().map(|j| j.limits).collect();
    let mut last = sp.positions.clone();
    let (mut worst, mut at, mut joint) = (0.0_f64, 0.0, 0);
    let stop_at = shift_duration(&p) + 5.5 * p.spec().step_period_s;
    walk_at_1_khz(&mut w, 0.0, stop_at, &mut sp, |t, sp| {
        for (j, l) in limits.iter().enumerate() {
            let r = (sp.positions[j] - last[j]).abs() / (l.velocity * TICK_S);
            if r > worst {
                (worst, at, joint) = (r, t, j);
            }
        }
        last.copy_from_slice(&sp.positions);
    });
    assert!(
        worst < 0.9,
        "joint {} moves {worst:.3} of its velocity limit in one tick at {at:.3} s",
        ctx.robot.joints()[joint].name
    );
}

/// The servo loop's tick samples ([`TickSamples`]) give what [`Walker::sample`] gives at every
/// tick of a walk with a stop, at 1 kHz (where the give's rates come from the neighbouring
/// ticks) and at 100 Hz (where they take two more evaluations a tick): positions exactly, the
/// rates to rounding. And each tick is evaluated once: a tick and its four look-ahead points
/// cost one evaluation at 1 kHz and three at 100 Hz in a steady walk, where sampling each point
/// costs fifteen.
#[test]
fn tick_samples_equal_the_walkers_and_evaluate_each_tick_once() {
    let p = plan();
    let ctx = p.context().clone();
    let limits: Vec<_> = ctx.robot.joints().iter().map(|j| j.limits).collect();
    for (rate, per_tick) in [(1000.0, 1), (100.0, 3)] {
        let period = 1.0 / rate;
        let mut w = Walker::standing(ctx.robot.clone(), &RobotRoles::default(), ctx.stand.clone());
        w.set_settings(settings());
        w.apply(p.clone(), true, 0.0).expect("apply");
        let points = 4;
        let mut ticks = TickSamples::new(ctx.robot.dof(), period, points);
        let (mut got, mut want) = (
            Setpoint::new(ctx.robot.dof()),
            Setpoint::new(ctx.robot.dof()),
        );
        let stop_at = shift_duration(&p) + 3.5 * p.spec().step_period_s;
        let (mut stopped, mut changes, mut n) = (false, 0, 0_u64);
        let (mut worst_v, mut worst_a, mut compared): (f64, f64, u64) = (0.0, 0.0, 0);
        for k in 0..(30.0 * rate) as u64 {
            let t = ticks.time(k);
            let g = w.generation();
            w.update(t).expect("update");
            if !stopped && t > stop_at {
                w.request_walk(false, t).expect("stop");
                stopped = true;
            }
            changes += u64::from(w.generation() != g);
            for i in k..=k + points as u64 {
                assert!(ticks.setpoint(&w, i, &mut got), "a tick sample at tick {i}");
                // Where the support phase changes within the differences' reach, the two may
                // take their samples on either side of the contact change by a rounding of the
                // time: compare the rates elsewhere.
                let mut phases = [Phase::DoubleStance; 4];
                let near = [
                    ticks.time(i) - GIVE_STEP_S,
                    ticks.time(i) + GIVE_STEP_S,
                    ticks.time(i.saturating_sub(1)),
                    ticks.time(i + 1),
                ];
                for (ph, t) in phases.iter_mut().zip(near) {
                    assert!(w.sample(t, &mut want), "a setpoint near tick {i}");
                    *ph = want.phase;
                }
                assert!(w.sample(ticks.time(i), &mut want), "a setpoint at tick {i}");
                assert_eq!(
                    got.positions, want.positions,
                    "the commands at tick {i} ({rate} Hz)"
                );
                assert_eq!(got.zmp, want.zmp, "the ZMP at tick {i}");
                if phases.iter().any(|&ph| ph != phases[0]) {
                    continue;
                }
                compared += 1;
                for (j, l) in limits.iter().enumerate() {
                    let dv = (got.velocities[j] - want.velocities[j]).abs();
                    worst_v = worst_v.max(dv / l.velocity);
                    worst_a = worst_a.max((got.accelerations[j] - want.accelerations[j]).abs());
                }
            }
            n = k;
            if stopped && w.state() == WalkState::Standing {
                break;
            }
        }
        assert_eq!(w.state(), WalkState::Standing, "the walk did not end");
        assert!(compared > n, "rates compared at {compared} ticks only");
        assert!(
            worst_v < 1e-7,
            "at {rate} Hz a streamed velocity differs from the walker's by {worst_v:.2e} of the \
             joint's velocity limit"
        );
        assert!(
            worst_a < 1e-3,
            "an acceleration differs by {worst_a:.2e} rad/s^2"
        );
        // Each tick adds one new tick at the end of the window; each change of the motion (the
        // stop, the stand reached) costs at most a whole window again.
        let most = per_tick * ((n + 1) + (points as u64 + 2) * (changes + 1));
        assert!(
            ticks.evaluations() <= most,
            "{} evaluations for {} ticks with {changes} changes of the motion at {rate} Hz (at \
             most {most})",
            ticks.evaluations(),
            n + 1
        );
        assert!(changes >= 2, "the walk's stop and stand were not seen");
    }
}
