//! The gait's inputs: one step's timing (period, double-support share, apex time, blend) and
//! geometry (length, swing height, arm swing, landing clearance), and the times they imply.

/// Step timing and geometry: the gait's inputs. Its serde form is the `gait:` section of the
/// params file and the `spec:` of `gait.yaml`: unknown keys are errors, a missing one takes the
/// default ([`GaitSpec::default`], the product's step); the params' validator checks the bounds.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaitSpec {
    /// Forward displacement of one step, m.
    pub step_length_m: f64,
    /// Swing-sole clearance at the apex, m.
    pub step_height_m: f64,
    /// One step (half a cycle), s.
    pub step_period_s: f64,
    /// Fraction of a step spent in double support.
    pub double_support_ratio: f64,
    /// Apex time as a fraction of single support.
    pub apex_ratio: f64,
    /// Fraction of single support, at each end, over which the swing leg blends into its
    /// footprint lock.
    pub blend_ratio: f64,
    /// Amplitude of the counter-phase arm swing at the shoulder pitch joints, rad (0: hold).
    pub arm_swing_rad: f64,
    /// How far above its footprint the swing sole arrives at the end of single support, m; it is
    /// set down on the footprint over the first [`SET_DOWN_RATIO`] of double support, while its
    /// share of the load is still small. Servo give and floor compliance leave the real robot
    /// lower than planned; a sole planned to meet the floor exactly meets it early, at the slow end
    /// of its descent, and takes load in single support.
    ///
    /// [`SET_DOWN_RATIO`]: super::footsteps::SET_DOWN_RATIO
    pub landing_clearance_m: f64,
}

/// The product's step: 4 cm long, 3 cm high, 0.6 s, 20 % double support.
impl Default for GaitSpec {
    fn default() -> Self {
        GaitSpec {
            step_length_m: 0.04,
            step_height_m: 0.03,
            step_period_s: 0.6,
            double_support_ratio: 0.2,
            apex_ratio: 0.5,
            blend_ratio: 0.25,
            arm_swing_rad: 0.0,
            landing_clearance_m: 0.001,
        }
    }
}

impl GaitSpec {
    /// Single-support duration, s.
    pub fn single_support_s(&self) -> f64 {
        self.step_period_s * (1.0 - self.double_support_ratio)
    }

    /// Times of the three key poses within a step: toe-off, apex, heel strike, s.
    pub fn key_times(&self) -> [f64; 3] {
        let ss = self.single_support_s();
        [0.0, ss * self.apex_ratio, ss]
    }

    /// One full cycle (two steps), s.
    pub fn cycle_s(&self) -> f64 {
        2.0 * self.step_period_s
    }
}
