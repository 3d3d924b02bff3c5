//! What the paper reports of its experiments, to print beside ours.

/// The paper's reported final e_K (Section IV) by scenario name: hole_y 27 %, hole_x 30 % (it
/// reports none for the hole along z); its posture change is shown only in photographs (Fig. 4
/// and 7).
pub const PAPER_E_K: [(&str, f64); 2] = [("hole_y", 0.27), ("hole_x", 0.30)];

/// The paper's final e_K for the experiment `scenario` (its name), if it reports one.
pub fn paper_e_k(scenario: &str) -> Option<f64> {
    PAPER_E_K
        .iter()
        .find(|(name, _)| *name == scenario)
        .map(|(_, e)| *e)
}
