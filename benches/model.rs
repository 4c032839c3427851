//! Criterion benches of the robot model on the 23-DOF Robo-Erectus URDF, one gait sample each.
//!
//! - `robo_erectus/rnea`: [`Robot::rnea`] alone (forward kinematics, velocity and acceleration
//!   pass, backward force pass), no external wrench: the counterpart of Pinocchio's `rnea`.
//! - `robo_erectus/fk_com`: [`Robot::forward_kinematics`] and [`Robot::center_of_mass`].
//! - `robo_erectus/full_evaluation`: everything the gait cost computes from the model at one
//!   sample in double support, given the base state:
//!   1. [`Robot::required_contact_wrench`] (forward kinematics and an RNEA with no contact),
//!   2. the centre of mass and [`zmp_from_wrench`],
//!   3. the sole centres, the support polygon of both feet and the ZMP's signed margin,
//!   4. [`split_min_norm`] of the contact wrench between the soles,
//!   5. [`Robot::rnea`] with the two foot wrenches as external wrenches (the joint torques).
//!
//!   Its counterpart in `benches/pin_rnea.py` is `rnea_fk_com` (forwardKinematics, centerOfMass,
//!   rnea), which does less: one RNEA, no contact split, no support polygon.
//! - `robo_erectus/base_for_fixed_link`: the floating base that keeps the stance sole still,
//!   which the gait computes before the evaluation above.
//! - `robo_erectus/leg_ik_closed_form` and `robo_erectus/leg_ik_iterative`: the left leg's
//!   inverse kinematics onto the sole pose of a random state, from a guess 0.05 rad off in every
//!   leg joint, by [`Chain::solve`] (closed form, the leg has the geometry) and by
//!   [`Chain::solve_iterative`] (damped Gauss-Newton).
//!
//! Each iteration takes the next of `STATES` random states (positions within the limits, random
//! velocities, accelerations and base motion), as the Pinocchio script does, so that no single
//! lucky state is measured. `benches/compare_pinocchio.sh` runs these and Pinocchio side by side.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Point2, UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use re_gait::model::{
    BaseState, Chain, ExternalWrench, Feet, GRAVITY, JointState, Motion, Placement, Robot,
    RobotRoles, Side, split_min_norm, zmp_from_wrench,
};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

const STATES: usize = 256;

struct Sample {
    base: BaseState,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

fn vec3(scale: f64, rng: &mut StdRng) -> Vector3<f64> {
    Vector3::from_fn(|_, _| rng.random_range(-scale..scale))
}

fn samples(robot: &Robot) -> Vec<Sample> {
    let mut rng = StdRng::seed_from_u64(7);
    let n = robot.dof();
    (0..STATES)
        .map(|_| {
            let rot = UnitQuaternion::from_scaled_axis(vec3(0.3, &mut rng));
            let pose = Placement {
                rot: *rot.to_rotation_matrix().matrix(),
                pos: Vector3::new(0.0, 0.0, 0.3) + vec3(0.05, &mut rng),
            };
            Sample {
                base: BaseState {
                    pose,
                    twist: Motion::new(vec3(1.0, &mut rng), vec3(1.0, &mut rng)),
                    accel: Motion::new(vec3(5.0, &mut rng), vec3(2.0, &mut rng)),
                },
                q: robot
                    .joints()
                    .iter()
                    .map(|j| rng.random_range(j.limits.lower..j.limits.upper))
                    .collect(),
                qd: (0..n).map(|_| rng.random_range(-1.0..1.0)).collect(),
                qdd: (0..n).map(|_| rng.random_range(-5.0..5.0)).collect(),
            }
        })
        .collect()
}

/// Steps 1 to 5 of the module docs; returns the margin and writes the torques into `tau`.
fn full_evaluation(
    robot: &Robot,
    feet: &Feet,
    ws: &mut re_gait::model::Workspace,
    s: &Sample,
    tau: &mut [f64],
) -> f64 {
    let total = robot.required_contact_wrench(
        ws,
        &s.base,
        JointState::new(&s.q, &s.qd, &s.qdd),
        GRAVITY,
        tau,
    );
    let com = robot.center_of_mass(ws);
    let zmp = zmp_from_wrench(&total).unwrap_or(Point2::new(com.x, com.y));
    let left = feet.get(Side::Left);
    let right = feet.get(Side::Right);
    let (lc, rc) = (left.sole_center_world(ws), right.sole_center_world(ws));
    let margin = feet.support_polygon(ws, &Side::BOTH).signed_distance(&zmp);
    let [wl, wr] = split_min_norm(&total, &lc, &rc);
    let ext = [
        ExternalWrench {
            link: left.sole,
            wrench: wl.about_origin(),
        },
        ExternalWrench {
            link: right.sole,
            wrench: wr.about_origin(),
        },
    ];
    robot.rnea(
        ws,
        &s.base,
        JointState::new(&s.q, &s.qd, &s.qdd),
        &ext,
        GRAVITY,
        tau,
    );
    margin + com.z
}

fn bench_model(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/robo_erectus.urdf");
    let robot = Robot::from_urdf_file(&path).expect("robo_erectus.urdf loads");
    let feet = Feet::find(&robot, &RobotRoles::default()).expect("both soles");
    let states = samples(&robot);
    let mut ws = robot.workspace();
    let mut tau = vec![0.0; robot.dof()];
    let mut group = c.benchmark_group("robo_erectus");

    let mut i = 0;
    group.bench_function("rnea", |b| {
        b.iter(|| {
            i = (i + 1) % STATES;
            let s = black_box(&states[i]);
            let w = robot.rnea(
                &mut ws,
                &s.base,
                JointState::new(&s.q, &s.qd, &s.qdd),
                &[],
                GRAVITY,
                &mut tau,
            );
            black_box((w, tau[0]))
        })
    });
    group.bench_function("fk_com", |b| {
        b.iter(|| {
            i = (i + 1) % STATES;
            let s = black_box(&states[i]);
            robot.forward_kinematics(&mut ws, &s.base.pose, &s.q);
            black_box(robot.center_of_mass(&ws))
        })
    });
    group.bench_function("full_evaluation", |b| {
        b.iter(|| {
            i = (i + 1) % STATES;
            let s = black_box(&states[i]);
            black_box(full_evaluation(&robot, &feet, &mut ws, s, &mut tau))
        })
    });
    let sole = feet.get(Side::Left).sole;
    let sole_pose = Placement::identity();
    group.bench_function("base_for_fixed_link", |b| {
        b.iter(|| {
            i = (i + 1) % STATES;
            let s = black_box(&states[i]);
            black_box(robot.base_for_fixed_link(&mut ws, sole, &sole_pose, &s.q, &s.qd, &s.qdd))
        })
    });
    let chain = Chain::new(&robot, sole);
    assert!(
        chain.has_closed_form(),
        "the Robo-Erectus leg has the closed-form geometry"
    );
    let targets: Vec<(Placement, Vec<f64>)> = states
        .iter()
        .map(|s| {
            let mut q = s.q.clone();
            q.iter_mut().for_each(|v| *v *= 0.5);
            let target = chain.tip_pose(&robot, &q);
            for &j in &chain.joints {
                q[j] += 0.05;
            }
            (target, q)
        })
        .collect();
    let mut q = vec![0.0; robot.dof()];
    for (name, closed) in [("leg_ik_closed_form", true), ("leg_ik_iterative", false)] {
        group.bench_function(name, |b| {
            b.iter(|| {
                i = (i + 1) % STATES;
                let (target, guess) = black_box(&targets[i]);
                q.copy_from_slice(guess);
                let r = if closed {
                    chain.solve(&robot, target, &mut q)
                } else {
                    chain.solve_iterative(&robot, target, &mut q)
                };
                black_box((r, q[0]))
            })
        });
    }
    group.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
}

criterion_group! {
    name = benches;
    config = config();
    targets = bench_model
}
criterion_main!(benches);
