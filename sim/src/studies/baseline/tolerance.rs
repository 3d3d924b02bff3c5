//! Tolerances with a provenance: `k · spread + floor`, the spread measured over runs from
//! float-level perturbations of the start posture (`crate::metrics::regression`).

use std::collections::BTreeMap;

use crate::error::Result;
use crate::metrics::summary::Summary;
use crate::scenario::loaded::Scenario;
use crate::studies::baseline::file::{Metric, ModeBaseline, Provenance};

/// The baseline entry for the nominal summary, its tolerances from the spread of the `perturbed`
/// summaries (runs of the same entry from perturbed start postures). Fails when a perturbed run
/// does not end as the nominal one (success, or a metric reached in one and not the other): a
/// baseline on that edge would pass or fail by rounding.
pub fn mode_baseline(
    nominal: &Summary,
    perturbed: &[Summary],
    provenance: &Provenance,
) -> std::result::Result<ModeBaseline, String> {
    let success = |s: &Summary| s.physics.as_ref().is_some_and(|p| p.success);
    if let Some(i) = perturbed
        .iter()
        .position(|p| success(p) != success(nominal))
    {
        return Err(format!(
            "perturbed run {} (start posture moved by ≤ {:e} rad) {} where the nominal run {}: the outcome is on a knife edge, not a baseline",
            i + 1,
            provenance.perturbation_rad,
            if success(&perturbed[i]) {
                "inserted"
            } else {
                "did not insert"
            },
            if success(nominal) {
                "inserted"
            } else {
                "did not"
            },
        ));
    }
    let runs: Vec<BTreeMap<&str, f64>> = perturbed
        .iter()
        .map(|p| {
            let metrics = p.regression_metrics().into_iter();
            metrics.map(|x| (x.name, x.value)).collect()
        })
        .collect();
    let (mut metrics, mut unpinned) = (BTreeMap::new(), BTreeMap::new());
    for m in nominal.regression_metrics() {
        let mut spread = 0.0_f64;
        for (i, run) in runs.iter().enumerate() {
            let v = run.get(m.name).copied().unwrap_or(f64::NAN);
            match (v.is_nan(), m.value.is_nan()) {
                (true, true) => {}
                (false, false) => spread = spread.max((v - m.value).abs()),
                _ => {
                    return Err(format!(
                        "{}: perturbed run {} {} it, the nominal run {}",
                        m.name,
                        i + 1,
                        if v.is_nan() {
                            "did not reach"
                        } else {
                            "reached"
                        },
                        if m.value.is_nan() { "did not" } else { "did" }
                    ));
                }
            }
        }
        let tolerance = provenance.k * spread + m.floor;
        let share = 100.0 * tolerance / m.value.abs();
        if tolerance >= provenance.pin_limit * m.value.abs() && spread > 0.0 {
            unpinned.insert(
                m.name.to_owned(),
                format!(
                    "not pinned: its spread over {} perturbed starts is {spread:.4} ({:.1} % of {:.4}), so a tolerance of {} × that + floor {} would be {share:.0} % of the value, too wide to catch a {:.0} % regression",
                    perturbed.len(),
                    100.0 * spread / m.value.abs(),
                    m.value,
                    provenance.k,
                    m.floor,
                    100.0 * provenance.pin_limit
                ),
            );
            continue;
        }
        let note = (tolerance >= 0.5 * m.value.abs()).then(|| {
            format!(
                "tolerance {tolerance:.4} is {share:.0} % of the value {:.4}: the perturbed starts do not move it; the floor {} is the metric's resolution",
                m.value, m.floor
            )
        });
        metrics.insert(
            m.name.to_owned(),
            Metric {
                value: m.value,
                tolerance,
                spread,
                floor: m.floor,
                note,
            },
        );
    }
    Ok(ModeBaseline {
        success: success(nominal),
        metrics,
        unpinned,
    })
}

/// `scenario` with every start joint angle moved by a draw in ±`amplitude` (seeded by `seed`).
pub fn perturbed_start(scenario: &Scenario, amplitude: f64, seed: u64) -> Result<Scenario> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    scenario.edited(|s| {
        for q in s.arm_a.q_init.iter_mut().chain(s.arm_b.q_init.iter_mut()) {
            *q += rng.random_range(-amplitude..=amplitude);
        }
    })
}
