//! Physics parameters of a trial. Every field documents its default and why; the defaults
//! come from the measurements in `docs/rapier-notes.md` §5–§7.

use serde::{Deserialize, Serialize};

/// Simulation settings (units: s, Hz, N·m, rad/s).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SimParams {
    /// Time step, s (default: 1/480). Chosen by the convergence study (docs/convergence.md): when
    /// it was chosen, 35 of the default sweep's 84 trials converged over dt, dt/2, dt/4 and 2x
    /// iterations at 1/480 s and 59 kept their class, against 30 and 53 with 1/240 s as the base
    /// (62 and 75 at today's defaults; a 1/960 s base converges 50).
    pub dt: f32,
    /// Solver iterations (default: 4): Rapier's `num_solver_iterations`, the substeps of each
    /// step (docs/rapier-notes.md §5.19); 8 gained little in the measurements.
    pub solver_iterations: usize,
    /// Biased solver passes per substep (default: 1, Rapier's `num_internal_pgs_iterations`).
    /// 2 converged 49 of 84 trials against 62 (docs/convergence.md, "Tried 2026-12-24").
    pub internal_pgs_iterations: usize,
    /// Unbiased (stabilisation) passes per substep (default: 1, Rapier's
    /// `num_internal_stabilization_iterations`); 2 converged 51 of 84.
    pub internal_stabilization_iterations: usize,
    /// Solve friction in the biased passes too (default: false, Rapier's
    /// `friction_in_bias_pass`: friction only in the unbiased pass); true converged 45 of 84.
    pub friction_in_bias_pass: bool,
    /// Solve the arm coupling's motors again in the unbiased (stabilisation) pass of each
    /// substep, as upstream Rapier does (default: true; false sets the vendored Rapier's
    /// `generic_motors_in_stabilization_pass` off). Positions are integrated between the two
    /// passes, so the second solve gives the hand a velocity its position never follows, and
    /// whatever the hand holds by friction rides on it: an object lifted in the hand climbs at
    /// about 2·g·h (h = dt / solver_iterations; 10 mm/s at the defaults). Off, the climb is
    /// gone but the hand floats free of the arm in that pass and other trials stop converging
    /// (docs/rapier-notes.md §5.21, docs/convergence.md "Tried 2026-12-25").
    pub arm_in_stabilization_pass: bool,
    /// Contact stiffness as a natural frequency, Hz (default: 120). Rapier's 30 Hz let light
    /// links sink 2–8 mm into curved objects; 120 Hz gives ≤ 1.8 mm.
    pub contact_frequency_hz: f32,
    /// Contact damping ratio (default: 10, rapier's default), of every contact.
    pub contact_damping_ratio: f32,
    /// Stiffness of contacts with a fixed body — the table, the stands, and the object the human
    /// reference holds where it was photographed — as a natural frequency, Hz (default: 60,
    /// Rapier's `static_contact_softness`, which it applies to any contact with a fixed body
    /// instead of `contact_frequency_hz`). 120 Hz, as the hand–object contacts, makes the human
    /// references steadier across timesteps but converges fewer trials (docs/convergence.md).
    pub static_contact_frequency_hz: f32,
    /// Viscous damping of every rotational degree of freedom of a hand that does not give its
    /// own (hand.json `gains.damping`: the Barrett, Karlsruhe and human hands do) — its
    /// revolute joints and the three rotations of its free root — N·m·s/rad (default: 0.1, the
    /// value Rapier gives every angular multibody DoF unless told otherwise; prismatic joints
    /// get none).
    /// Rapier makes it implicit: it adds `substep · damping` to the joint-space mass matrix,
    /// which for a 10–70 g finger link is larger than the link's own inertia, so the effective
    /// mass of a fingertip contact — and with it the stiffness of Rapier's mass-relative soft
    /// contacts — falls with the timestep (docs/rapier-notes.md §5.14). The convergence study
    /// over 0–1 (docs/convergence.md "Joint damping"): 21 of 84 trials converge without
    /// damping, 48 at 0.1, 58 at 0.3 for every hand, which the Barrett, Karlsruhe and human
    /// hands give (the human references then close in up to 3.9 s, hence `close_timeout_s`
    /// 5 s).
    pub joint_damping: f32,
    /// Speculative-contact margin, m (default: 0.02, Rapier's, sized for metre-scale bodies).
    /// Between two links of the hand `self_contact_margin_m` applies instead; for every other
    /// pair 0.004 m ran the default sweep 2x faster (before that margin existed) but moves
    /// trials whose class is otherwise stable (the human Large Diameter reference loses its
    /// contacts at 2x iterations), so it is not the default (docs/performance.md).
    pub prediction_distance_m: f32,
    /// Speculative margin between two links of the hand, m (default: 0.004). Links of
    /// neighbouring fingers sit 4–20 mm apart for the whole trial; inside the 20 mm margin above
    /// each of their ~170 points would be a multibody constraint (a mass-matrix solve) every
    /// step, though none can close that gap within a step (1.9 m/s at 4 mm and 480 Hz). Hand–
    /// hand solver contacts farther apart than this are dropped before the solver (a contact
    /// hook); hand–object and hand–fixture contacts keep the full margin.
    pub self_contact_margin_m: f32,
    /// Solve friction between two rigid bodies (the object on the table or its stand) per
    /// contact point with Coulomb's law instead of Rapier's simplified model (one friction
    /// constraint per manifold plus a twist constraint), default: false. Hand contacts are
    /// multibody contacts, which Rapier always solves per point with Coulomb's law.
    pub coulomb_friction: bool,
    /// Gravity along −z, m/s² (default: 9.81).
    pub gravity: f32,
    /// Friction of hand links (default: 0.8, rubber-like pads on plastic/metal).
    pub hand_friction: f32,
    /// A closing joint is stalled when |q̇| stays below this, rad/s (default: 0.15; at stall
    /// the joints creep at 0.06–0.08 rad/s, so 0.05 would never fire).
    pub stall_velocity: f32,
    /// ... for at least this long, s (default: 0.05).
    pub stall_dwell_s: f32,
    /// Closing gives up after this long, s (default: 5; the human references, damped like the
    /// robots, close in up to 3.9 s).
    pub close_timeout_s: f32,
    /// Time to settle the preshape before anything moves, s (default: 0.05).
    pub settle_s: f32,
    /// Time the stalled fingers keep squeezing after the last one stalls, before the contacts
    /// are taken and the hold test starts, s (default: 0: closing ends at the last stall, the
    /// SPEC's "until every finger stalls"). A squeezed grasp then comes to rest; measured over
    /// the convergence table in docs/convergence.md ("Tried 2026-12-25").
    pub squeeze_s: f32,
    /// The arm: the wrist follows its command through a compliant coupling whose force is
    /// limited to this, N (default: 150, a KUKA LWR-class arm at the wrist).
    pub arm_force_limit_n: f32,
    /// ... and whose torque is limited to this, N·m (default: 15).
    pub arm_torque_limit_nm: f32,
    /// Translational stiffness of the coupling, N/m (default: 5000, the stiff end of an LWR's
    /// Cartesian impedance).
    pub arm_stiffness_n_m: f32,
    /// Rotational stiffness of the coupling, N·m/rad (default: 300).
    pub arm_rot_stiffness_nm_rad: f32,
    /// Damping ratio of the coupling, from the hand's mass (default: 1, critical).
    pub arm_damping_ratio: f32,
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            dt: 1.0 / 480.0,
            solver_iterations: 4,
            internal_pgs_iterations: 1,
            internal_stabilization_iterations: 1,
            friction_in_bias_pass: false,
            arm_in_stabilization_pass: true,
            contact_frequency_hz: 120.0,
            contact_damping_ratio: 10.0,
            static_contact_frequency_hz: 60.0,
            joint_damping: 0.1,
            prediction_distance_m: 0.02,
            self_contact_margin_m: 0.004,
            coulomb_friction: false,
            gravity: 9.81,
            hand_friction: 0.8,
            stall_velocity: 0.15,
            stall_dwell_s: 0.05,
            close_timeout_s: 5.0,
            settle_s: 0.05,
            squeeze_s: 0.0,
            arm_force_limit_n: 150.0,
            arm_torque_limit_nm: 15.0,
            arm_stiffness_n_m: 5000.0,
            arm_rot_stiffness_nm_rad: 300.0,
            arm_damping_ratio: 1.0,
        }
    }
}

impl SimParams {
    /// Checks ranges; returns a message naming the bad field.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |v: f32, n: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{n} must be > 0, got {v}"))
            }
        };
        pos(self.dt, "dt")?;
        pos(self.contact_frequency_hz, "contact_frequency_hz")?;
        pos(self.contact_damping_ratio, "contact_damping_ratio")?;
        pos(
            self.static_contact_frequency_hz,
            "static_contact_frequency_hz",
        )?;
        if !(self.joint_damping.is_finite() && self.joint_damping >= 0.0) {
            return Err(format!(
                "joint_damping must be >= 0, got {}",
                self.joint_damping
            ));
        }
        pos(self.prediction_distance_m, "prediction_distance_m")?;
        if self.prediction_distance_m > 0.1 {
            return Err(format!(
                "prediction_distance_m must be <= 0.1 m, got {}",
                self.prediction_distance_m
            ));
        }
        pos(self.self_contact_margin_m, "self_contact_margin_m")?;
        pos(self.stall_velocity, "stall_velocity")?;
        pos(self.stall_dwell_s, "stall_dwell_s")?;
        pos(self.close_timeout_s, "close_timeout_s")?;
        pos(self.arm_force_limit_n, "arm_force_limit_n")?;
        pos(self.arm_torque_limit_nm, "arm_torque_limit_nm")?;
        pos(self.arm_stiffness_n_m, "arm_stiffness_n_m")?;
        pos(self.arm_rot_stiffness_nm_rad, "arm_rot_stiffness_nm_rad")?;
        pos(self.arm_damping_ratio, "arm_damping_ratio")?;
        if !(self.gravity.is_finite()
            && self.hand_friction.is_finite()
            && self.hand_friction >= 0.0
            && self.settle_s >= 0.0)
        {
            return Err(
                "gravity, hand_friction and settle_s must be finite (friction, settle >= 0)".into(),
            );
        }
        if self.solver_iterations == 0 || self.solver_iterations > 1000 || self.dt > 0.02 {
            return Err("solver_iterations must be in [1, 1000] and dt <= 0.02 s".into());
        }
        if self.internal_pgs_iterations == 0
            || self.internal_pgs_iterations > 100
            || self.internal_stabilization_iterations > 100
        {
            return Err(
                "internal_pgs_iterations must be in [1, 100] and internal_stabilization_iterations in [0, 100]"
                    .into(),
            );
        }
        if self.dt < 1e-5 || self.close_timeout_s > 60.0 || self.settle_s > 10.0 {
            return Err(
                "dt must be >= 1e-5 s, close_timeout_s <= 60 s and settle_s <= 10 s".into(),
            );
        }
        if !(self.squeeze_s.is_finite() && (0.0..=10.0).contains(&self.squeeze_s)) {
            return Err(format!(
                "squeeze_s must be in [0, 10] s, got {}",
                self.squeeze_s
            ));
        }
        Ok(())
    }
}
