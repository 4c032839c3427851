use re_gait::gait::evaluate::{evaluate, Balance, CostSettings, EvalScratch};
use re_gait::gait::*;
use re_gait::model::Robot;
use std::sync::Arc;
fn main() {
    let path = std::env::args().nth(1).unwrap_or("urdf/robo_erectus.urdf".into());
    let robot = Arc::new(Robot::from_urdf_file(&path).unwrap());
    let nominal = vec![0.0; robot.dof()];
    let stand = StandPose::compute(&robot, &nominal, 0.03).unwrap();
    println!("stand base {:?} com {:?}", stand.base.pos, stand.com);
    let ctx = Arc::new(GaitContext::new(robot.clone(), stand).unwrap());
    let spec = GaitSpec { step_length_m: 0.04, step_height_m: 0.03, step_period_s: 0.5, double_support_ratio: 0.2, apex_ratio: 0.5, blend_ratio: 0.25, arm_swing_rad: 0.0 };
    let key = KeyPoses::initial(&ctx, &spec).unwrap();
    for k in &key.poses { println!("{:?}", &k[..12.min(k.len())].iter().map(|v| (v*1000.0).round()/1000.0).collect::<Vec<_>>()); }
    let plan = GaitPlan::new(ctx.clone(), spec, key).unwrap();
    let settings = CostSettings { zmp_weight: 0.5, zmp_scale_m: 0.01, torque_scale_nm: 1.0, samples_per_step: 100, min_zmp_margin_m: 0.005, balance: if ctx.lateral { Balance::Full } else { Balance::Sagittal } };
    let mut sc = EvalScratch::new(&plan);
    let mut rec = Vec::new();
    let e = evaluate(&plan, &settings, &mut sc, Some(&mut rec));
    println!("{e:#?}");
    for r in rec.iter().step_by(10) { println!("t {:.3} ph {:?} zmp ({:.4},{:.4}) des ({:.4},{:.4}) m {:.4} com ({:.4},{:.4},{:.4}) maxtau {:.3}", r.sample.t, r.sample.phase, r.zmp.x, r.zmp.y, r.desired.x, r.desired.y, r.margin, r.com.x, r.com.y, r.com.z, r.tau.iter().fold(0.0f64, |a, b| a.max(b.abs()))); }
    {
        let mut sc2 = plan.scratch();
        let mut smp = re_gait::gait::GaitSample::new(robot.dof());
        let mut ps = re_gait::gait::plan::PoseSample { q: vec![0.0; robot.dof()], base: re_gait::model::Placement::identity() };
        let mut tmp = vec![0.0; robot.dof()];
        for i in 0..200 { let t = i as f64 * 0.005; if plan.sample(t, &mut smp, &mut sc2).is_err() { let r = plan.pose_at(t, &mut ps, &mut tmp); println!("fail t={t:.3} {:?}", r); } }
    }
    let t0 = std::time::Instant::now();
    let n = 50;
    for _ in 0..n { evaluate(&plan, &settings, &mut sc, None); }
    println!("eval {:.3} ms", t0.elapsed().as_secs_f64() * 1e3 / n as f64);
}
#[allow(dead_code)]
fn dbg_fail() {}
