//! Touchdown timing: a swing foot that meets the floor before or after the plan's touchdown moves
//! the walk's phase, rather than being driven on through the floor or set down in the air.
//!
//! The walk is one checked motion played against a clock (the walker's walk time). This module
//! decides, tick by tick, how fast that clock runs, from the feet's measured normal forces:
//!
//! - **Early**: the landing foot carries [`TouchdownSettings::contact_force_n`] more than
//!   [`TouchdownSettings::on_time_s`] and at most [`TouchdownSettings::early_window_s`] before
//!   the plan's footfall (the end of its set-down). The time left is owed to the clock and paid
//!   by running it faster (at most `1 + max_speedup` times, and no faster than the joints'
//!   velocity limits allow at the planned rates), so the weight transfer starts when the foot is
//!   down; and the sole is held at the height where it met the floor while the plan would take it
//!   on down, rather than driven through the floor (raising that side of the pelvis).
//! - **Late**: the landing foot still carries nothing `on_time_s` after the plan's footfall.
//!   The clock stops, so the weight stays on the stance foot, and that foot's sole is lowered at
//!   [`TouchdownSettings::extend_rate_m_s`] until it carries the contact force or
//!   [`TouchdownSettings::max_delay_s`] have passed; then the clock runs again.
//!
//! A sole's offset (lowered or raised, at most [`TouchdownSettings::max_extension_m`]) is kept
//! while that foot stands (the floor is lower or higher there) and taken back at
//! `extend_rate_m_s` while it is in the air again, or while the robot stands.
//!
//! Every streamed pose is still a pose of the checked walk (played at another pace), plus the
//! soles' offsets; the node sends both through the same limit clamp and rate guard as every
//! setpoint. Without readings of the feet (no topic, or none recent) the clock runs at 1.

use super::context::GaitContext;
use super::setpoint::Landing;
use crate::model::{IkError, Placement, Side};

/// Lower the sole of `side` by `dz` m along the base's z in the joint positions `q` (its leg's
/// joints solved again, the rest kept).
pub fn lower_sole(ctx: &GaitContext, side: Side, dz: f64, q: &mut [f64]) -> Result<(), IkError> {
    let mut sole = ctx.robot.pose_in_root(ctx.feet.get(side).sole, q);
    sole.pos.z -= dz;
    ctx.solve_leg(side, &Placement::identity(), &sole, q)
}

/// Settings (`node.touchdown`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TouchdownSettings {
    /// A foot whose normal force reaches this is on the floor, N.
    pub contact_force_n: f64,
    /// A landing foot's contact counts as an early footfall only this close to the planned one,
    /// s (before it, a contact is a stumble, not a footfall).
    pub early_window_s: f64,
    /// A footfall within this of the planned one is on time, s: earlier is early, a foot still
    /// unloaded this long after it is late (the servos' lag puts a footfall on a flat floor a
    /// little after the plan's).
    pub on_time_s: f64,
    /// Longest wait for a late foot, s.
    pub max_delay_s: f64,
    /// Speed the late foot's sole is lowered at while the clock waits, and taken back at, m/s.
    pub extend_rate_m_s: f64,
    /// Largest offset of a sole, lowered or raised, m.
    pub max_extension_m: f64,
    /// While an early footfall is paid back the clock runs at most `1 + max_speedup` times.
    pub max_speedup: f64,
}

/// What the servo loop knows at a tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TouchdownInput {
    /// The foot the walk is landing now and where it is in the plan; `None` while standing,
    /// starting or stopping.
    pub landing: Option<Landing>,
    /// Per foot (left, right): on the floor or not; `None` when there is no recent reading.
    pub contact: [Option<bool>; 2],
    /// The fastest the clock may run now for the joints' velocity limits (planned rates times
    /// this within a share of the limits); at least 1.
    pub max_clock_rate: f64,
}

/// Where the footfall cycle is.
#[derive(Clone, Copy, Debug, PartialEq)]
enum State {
    /// No step under way.
    Idle,
    /// This foot is landing and has not yet come down.
    Landing { side: Side },
    /// This foot came down early on a floor this high (m above the plan's): its sole is held
    /// there while the plan would go on down.
    Landed { side: Side, floor_m: f64 },
    /// This foot came down (on time, or after a wait).
    Down { side: Side },
    /// This foot's planned footfall has passed without contact; waited so far, s.
    Waiting { side: Side, waited_s: f64 },
}

impl State {
    fn side(self) -> Option<Side> {
        match self {
            State::Idle => None,
            State::Landing { side }
            | State::Landed { side, .. }
            | State::Down { side }
            | State::Waiting { side, .. } => Some(side),
        }
    }
}

/// The touchdown timing's state.
#[derive(Clone, Debug)]
pub struct Touchdown {
    settings: TouchdownSettings,
    state: State,
    /// Walk time still owed to the clock for early footfalls, s.
    owed_s: f64,
    /// Each sole's offset, m (left, right; positive lowered, negative raised).
    extension: [f64; 2],
    /// Early and late footfalls seen.
    early: u64,
    late: u64,
    /// The clock's total lead over real time from all shifts, s (early ones add, waits take).
    shifted_s: f64,
}

impl Touchdown {
    /// Timing with `settings`, nothing pending.
    pub fn new(settings: TouchdownSettings) -> Touchdown {
        Touchdown {
            settings,
            state: State::Idle,
            owed_s: 0.0,
            extension: [0.0; 2],
            early: 0,
            late: 0,
            shifted_s: 0.0,
        }
    }

    /// Forget what is pending and drop the soles' offsets at once: for a stream that no longer
    /// follows the walker (held, returning, or down), which streams none of it.
    pub fn reset(&mut self) {
        self.state = State::Idle;
        self.owed_s = 0.0;
        self.extension = [0.0; 2];
    }

    /// How much each sole (left, right) is to be lowered now, m (negative: raised).
    pub fn extension(&self) -> [f64; 2] {
        self.extension
    }

    /// Early and late footfalls so far.
    pub fn counts(&self) -> (u64, u64) {
        (self.early, self.late)
    }

    /// The clock's total lead over real time, s.
    pub fn shifted_s(&self) -> f64 {
        self.shifted_s
    }

    /// The settings.
    pub fn settings(&self) -> &TouchdownSettings {
        &self.settings
    }

    /// One tick of `dt` s: the rate the walk's clock is to run at until the next tick (walk
    /// seconds per second: 1 as planned, 0 waiting for a late foot, more while paying back an
    /// early one).
    pub fn step(&mut self, input: &TouchdownInput, dt: f64) -> f64 {
        let s = self.settings;
        let dt = dt.max(0.0);
        let step = s.extend_rate_m_s * dt;
        let toward_none = |e: f64| {
            if e > 0.0 {
                (e - step).max(0.0)
            } else {
                (e + step).min(0.0)
            }
        };
        let mut rate = 1.0;
        let Some(l) = input.landing else {
            // Standing, starting or stopping: both feet stay down; the offsets go.
            self.state = State::Idle;
            self.owed_s = 0.0;
            self.extension = self.extension.map(toward_none);
            return rate;
        };
        let i = l.side as usize;
        if self.state.side() != Some(l.side) {
            self.state = State::Landing { side: l.side };
        }
        let contact = input.contact[i];
        let lim = s.max_extension_m;
        match self.state {
            State::Landing { side } => {
                // In the air: the foot takes the offset of its last stance back.
                self.extension[i] = toward_none(self.extension[i]);
                if l.left_s > s.on_time_s && l.left_s <= s.early_window_s && contact == Some(true) {
                    self.early += 1;
                    self.owed_s += l.left_s;
                    // Where the sole is commanded now is where the floor is.
                    let floor_m = l.height_m - self.extension[i];
                    self.state = State::Landed { side, floor_m };
                } else if l.left_s <= -s.on_time_s && contact == Some(false) && s.max_delay_s > 0.0
                {
                    self.late += 1;
                    self.state = State::Waiting {
                        side,
                        waited_s: 0.0,
                    };
                } else if l.left_s <= s.on_time_s && contact == Some(true)
                    || l.left_s <= -s.on_time_s
                {
                    self.state = State::Down { side };
                }
            }
            State::Landed { floor_m, .. } => {
                self.extension[i] = (l.height_m - floor_m).clamp(-lim, lim);
            }
            State::Down { .. } | State::Idle | State::Waiting { .. } => {}
        }
        if let State::Waiting { side, waited_s } = &mut self.state {
            if contact == Some(false) && *waited_s < s.max_delay_s - 1e-9 {
                rate = 0.0;
                *waited_s += dt;
                self.extension[i] = (self.extension[i] + step).min(lim);
            } else {
                self.state = State::Down { side: *side };
            }
        }
        if self.owed_s > 0.0 && rate > 0.0 && dt > 0.0 {
            let boost = (input.max_clock_rate - 1.0).clamp(0.0, s.max_speedup);
            let pay = self.owed_s.min(boost * dt);
            self.owed_s -= pay;
            rate += pay / dt;
        }
        self.shifted_s += (rate - 1.0) * dt;
        rate
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> TouchdownSettings {
        TouchdownSettings {
            contact_force_n: 10.0,
            early_window_s: 0.1,
            on_time_s: 0.02,
            max_delay_s: 0.1,
            extend_rate_m_s: 0.05,
            max_extension_m: 0.008,
            max_speedup: 1.0,
        }
    }

    fn at(side: Side, left_s: f64, height_m: f64) -> Option<Landing> {
        Some(Landing {
            side,
            left_s,
            height_m,
        })
    }

    fn input(landing: Option<Landing>, contact: [Option<bool>; 2]) -> TouchdownInput {
        TouchdownInput {
            landing,
            contact,
            max_clock_rate: 3.0,
        }
    }

    const DT: f64 = 0.01;
    const R: Side = Side::Right;
    const AIR: [Option<bool>; 2] = [Some(true), Some(false)];
    const DOWN: [Option<bool>; 2] = [Some(true), Some(true)];

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    /// The right foot meets the floor 40 ms early, its sole 4 mm up: 40 ms are owed, paid at
    /// twice the pace (max_speedup 1) over 4 ticks, and the sole is held 4 mm up (raised by
    /// what the plan goes on down) through the set-down and the right foot's next stance.
    #[test]
    fn an_early_footfall_runs_the_clock_ahead_and_holds_the_sole_where_it_met_the_floor() {
        let mut td = Touchdown::new(settings());
        assert_eq!(td.step(&input(at(R, 0.2, 0.02), AIR), DT), 1.0);
        // A contact further than the window from the planned footfall is not one.
        assert_eq!(td.step(&input(at(R, 0.15, 0.01), DOWN), DT), 1.0);
        assert_eq!(td.extension(), [0.0; 2]);
        let mut rates = vec![td.step(&input(at(R, 0.04, 0.004), DOWN), DT)];
        assert_eq!(td.extension(), [0.0; 2], "held where it is at contact");
        for (left, h) in [
            (0.02, 0.002),
            (0.0, 0.0),
            (-0.02, 0.0),
            (-0.04, 0.0),
            (-0.05, 0.0),
        ] {
            rates.push(td.step(&input(at(R, left, h), DOWN), DT));
        }
        let want = [2.0, 2.0, 2.0, 2.0, 1.0, 1.0];
        assert!(
            rates.iter().zip(want).all(|(r, w)| close(*r, w)),
            "{rates:?}"
        );
        assert!(close(td.shifted_s(), 0.04));
        assert_eq!(td.counts(), (1, 0));
        assert!(close(td.extension()[1], -0.004), "{:?}", td.extension());
        // The left foot lands next: the right sole stays up...
        td.step(
            &input(at(Side::Left, 0.3, 0.0), [Some(false), Some(true)]),
            DT,
        );
        assert!(close(td.extension()[1], -0.004));
        // ...and comes back while the right foot is in the air again.
        td.step(&input(at(R, 0.4, 0.01), AIR), DT);
        assert!(close(td.extension()[1], -0.0035));
    }

    /// The joints' velocity room caps the pace: 1.25 allows a quarter more per tick.
    #[test]
    fn the_pay_back_is_no_faster_than_the_velocity_room_allows() {
        let mut td = Touchdown::new(settings());
        let mut i = input(at(Side::Left, 0.05, 0.003), DOWN);
        i.max_clock_rate = 1.25;
        let r = td.step(&i, DT);
        assert!(close(r, 1.25), "{r}");
        i.max_clock_rate = 0.9;
        assert_eq!(
            td.step(&i, DT),
            1.0,
            "never slower than planned to pay back"
        );
    }

    /// A footfall within `on_time_s` of the plan's, before or after, moves nothing.
    #[test]
    fn a_footfall_a_little_before_or_after_the_plan_is_on_time() {
        for first in [0.015, -0.015] {
            let mut td = Touchdown::new(settings());
            for left in [0.05, 0.03] {
                assert_eq!(td.step(&input(at(R, left, 0.001), AIR), DT), 1.0);
            }
            for left in [first, first - 0.01, first - 0.04] {
                assert_eq!(td.step(&input(at(R, left, 0.0), DOWN), DT), 1.0);
            }
            assert_eq!(td.counts(), (0, 0), "footfall {first} s before the plan's");
            assert_eq!(td.extension(), [0.0; 2]);
        }
    }

    /// The right foot is still in the air 20 ms after its planned footfall: the clock waits and
    /// the right sole goes down at 0.05 m/s until the foot carries weight; the lowering stays
    /// through the right foot's stance and is taken back while it swings next.
    #[test]
    fn a_late_footfall_stops_the_clock_and_lowers_the_foot_until_it_lands() {
        let mut td = Touchdown::new(settings());
        assert_eq!(td.step(&input(at(R, -0.01, 0.0), AIR), DT), 1.0);
        let rates: Vec<f64> = (0..3)
            .map(|_| td.step(&input(at(R, -0.02, 0.0), AIR), DT))
            .collect();
        assert_eq!(rates, [0.0; 3]);
        assert!(close(td.extension()[1], 0.0015));
        assert_eq!(td.extension()[0], 0.0);
        assert_eq!(td.step(&input(at(R, -0.02, 0.0), DOWN), DT), 1.0);
        assert_eq!(td.step(&input(at(R, -0.03, 0.0), DOWN), DT), 1.0);
        assert_eq!(td.counts(), (0, 1));
        assert!(close(td.shifted_s(), -0.03));
        // Kept while the right foot stands and the left one lands...
        td.step(
            &input(at(Side::Left, 0.3, 0.0), [Some(false), Some(true)]),
            DT,
        );
        assert!(close(td.extension()[1], 0.0015));
        // ...and taken back while the right one is in the air again.
        td.step(&input(at(R, 0.3, 0.0), AIR), DT);
        assert!(close(td.extension()[1], 0.001));
        for _ in 0..5 {
            td.step(&input(at(R, 0.2, 0.01), AIR), DT);
        }
        assert_eq!(td.extension()[1], 0.0);
    }

    /// A foot that never lands: the clock waits `max_delay_s` and runs on; the lowering stops
    /// at `max_extension_m`; standing afterwards takes it back at the lowering's rate.
    #[test]
    fn the_wait_and_the_lowering_are_bounded() {
        let mut s = settings();
        s.max_extension_m = 0.002;
        let mut td = Touchdown::new(s);
        let air = [Some(false), Some(true)];
        let stopped = (0..30)
            .map(|_| td.step(&input(at(Side::Left, -0.05, 0.0), air), DT))
            .filter(|&r| r == 0.0)
            .count();
        assert_eq!(stopped, 10, "0.1 s at 10 ms a tick");
        assert_eq!(td.extension(), [0.002, 0.0]);
        td.step(&input(None, DOWN), DT);
        assert!(close(td.extension()[0], 0.0015));
    }

    /// Without readings of the feet nothing moves the clock or the soles.
    #[test]
    fn without_readings_the_clock_runs_as_planned() {
        let mut td = Touchdown::new(settings());
        for landing in [
            at(Side::Left, 0.05, 0.003),
            at(Side::Left, 0.01, 0.0),
            at(Side::Left, -0.05, 0.0),
            None,
            at(R, 0.02, 0.001),
            at(R, -0.1, 0.0),
        ] {
            assert_eq!(td.step(&input(landing, [None, None]), DT), 1.0);
        }
        assert_eq!(td.counts(), (0, 0));
        assert_eq!(td.extension(), [0.0; 2]);
    }

    /// Lowering the left sole 5 mm from the stand moves it 5 mm down the base's z, keeps its
    /// orientation, and leaves the right leg alone (forward kinematics of the result).
    #[test]
    fn a_lowered_sole_is_lower_by_that_much_and_nothing_else_moves() {
        let robot = std::sync::Arc::new(
            crate::model::Robot::from_urdf_str(include_str!("../../urdf/robo_erectus.urdf"))
                .expect("the checked-in URDF"),
        );
        let ctx = GaitContext::standing(robot.clone(), &crate::model::RobotRoles::default(), 0.03)
            .expect("stand");
        let mut q = ctx.stand.q.clone();
        let sole = |side: Side, q: &[f64]| robot.pose_in_root(ctx.feet.get(side).sole, q);
        let (l0, r0) = (sole(Side::Left, &q), sole(Side::Right, &q));
        lower_sole(&ctx, Side::Left, 0.005, &mut q).expect("reachable");
        let (l1, r1) = (sole(Side::Left, &q), sole(Side::Right, &q));
        let d = l1.pos - l0.pos;
        assert!(
            (d.z + 0.005).abs() < 1e-9 && d.x.abs() < 1e-9 && d.y.abs() < 1e-9,
            "{d}"
        );
        assert!((l1.rot - l0.rot).norm() < 1e-9);
        assert!((r1.pos - r0.pos).norm() < 1e-12 && (r1.rot - r0.rot).norm() < 1e-12);
        let moved = (0..q.len()).filter(|&j| q[j] != ctx.stand.q[j]).count();
        assert!(
            (2..=6).contains(&moved),
            "only the left leg's joints move ({moved})"
        );
    }
}
