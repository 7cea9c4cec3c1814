//! Pressure ringing: the rms oscillation of the material's mean pressure about its running
//! mean, the weakly compressible scheme's acoustic modes seen in one number per run
//! (docs/accuracy.md, "The steep slopes ring").

/// Time constants of the running mean per quarter-wave period 4 h / c0 of the material's
/// initial height h: long against the acoustic modes, short against the flow.
pub const PERIODS_PER_TIME_CONSTANT: f64 = 2.0;

/// Time constants of the start-up, when a scene's pressure builds from its initial state:
/// the running means restart from the sample at its end, and the squared deviations are
/// averaged from then on.
pub const MEAN_SPIN_UP_TIME_CONSTANTS: f64 = 2.0;

/// Time constants before the largest figure counts (the running means have then had 3 τ).
pub const SPIN_UP_TIME_CONSTANTS: f64 = 5.0;

/// Running mean p̃ of the mean pressure p̄ (a double exponential mean, 2 m₁ − m₂ with
/// m₁ = EMA(p̄) and m₂ = EMA(m₁), which follows a linear trend without lag) and the running
/// mean of (p̄/p̃ − 1)², all over the time constant τ.
#[derive(Debug, Clone, Default)]
pub struct PressureRinging {
    time_constant_s: f64,
    /// (m₁, m₂), Pa.
    means_pa: Option<(f64, f64)>,
    variance: f64,
    elapsed_s: f64,
    /// Largest rms relative oscillation once the running means have spun up (t ≥ 5τ).
    pub max_rms: f64,
    /// The rms relative oscillation after the last step.
    pub rms: f64,
}

impl PressureRinging {
    /// A tracker for material of initial height `height_m` at sound speed `c0`.
    pub fn new(height_m: f64, sound_speed_m_s: f64) -> Self {
        let period = 4.0 * height_m.max(0.0) / sound_speed_m_s;
        Self { time_constant_s: PERIODS_PER_TIME_CONSTANT * period, ..Default::default() }
    }

    /// Takes the mean pressure `mean_pa` after a step of `dt_s`. A mean pressure at 0 (no
    /// material under pressure) leaves the figures as they were.
    pub fn record(&mut self, mean_pa: f64, dt_s: f64) {
        if !(mean_pa.is_finite() && mean_pa > 0.0 && self.time_constant_s > 0.0) {
            return;
        }
        let a = (dt_s / self.time_constant_s).min(1.0);
        let start_up = MEAN_SPIN_UP_TIME_CONSTANTS * self.time_constant_s;
        let restart = self.elapsed_s < start_up && self.elapsed_s + dt_s >= start_up;
        let (m1, m2) = if restart { (mean_pa, mean_pa) } else { self.means_pa.unwrap_or((mean_pa, mean_pa)) };
        let m1 = m1 + a * (mean_pa - m1);
        let m2 = m2 + a * (m1 - m2);
        self.means_pa = Some((m1, m2));
        let level = 2.0 * m1 - m2;
        let e = if level > 0.0 { mean_pa / level - 1.0 } else { 0.0 };
        self.elapsed_s += dt_s;
        if self.elapsed_s < start_up {
            return;
        }
        self.variance += a * (e * e - self.variance);
        self.rms = self.variance.sqrt();
        if self.elapsed_s >= SPIN_UP_TIME_CONSTANTS * self.time_constant_s {
            self.max_rms = self.max_rms.max(self.rms);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(signal: impl Fn(f64) -> f64) -> PressureRinging {
        // A layer 0.029 m deep at c0 = 10 m/s: quarter-wave period 11.6 ms, τ = 58 ms.
        let mut r = PressureRinging::new(0.029, 10.0);
        let dt = 1e-4;
        for k in 0..20_000 {
            r.record(signal(k as f64 * dt), dt);
        }
        r
    }

    #[test]
    fn a_steady_pressure_does_not_ring() {
        let r = run(|_| 600.0);
        assert_eq!((r.rms, r.max_rms), (0.0, 0.0));
    }

    #[test]
    fn an_oscillation_at_the_acoustic_period_reads_its_rms() {
        // ±50 % at 90 Hz: rms 0.5/√2 = 0.354; the running mean's own ripple takes a few %.
        let r = run(|t| 600.0 * (1.0 + 0.5 * (2.0 * std::f64::consts::PI * 90.0 * t).sin()));
        assert!((r.rms / (0.5 / 2f64.sqrt()) - 1.0).abs() < 0.05, "{r:?}");
    }

    #[test]
    fn a_slow_trend_is_not_ringing() {
        // The pressure doubling over the 2 s, as a flow's own evolution might: a single
        // exponential mean would lag it by τ ṗ/p ≈ 2.9 %.
        let r = run(|t| 600.0 * (1.0 + 0.5 * t));
        assert!(r.max_rms < 0.005, "{r:?}");
    }
}
