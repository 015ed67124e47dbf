//! Experiment knobs shared by the `bar` and `trace` examples: environment
//! variables that override the SCP settings of a mission.
//!
//! BAR_TRUST, BAR_TRUST0 (max and initial trust radius), BAR_TOL, BAR_LOITER,
//! BAR_NODES (quadrature nodes), BAR_STALL, BAR_ETOL, BAR_LMARGIN,
//! BAR_EARLY, BAR_ITERS, BAR_POLISH (polish_below), BAR_PTRUST.

use planner::scp::ScpSettings;

pub fn tune(scp: &mut ScpSettings) {
    let get = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    let real: [(&str, &mut f64); 8] = [
        ("BAR_TRUST", &mut scp.max_trust_radius),
        ("BAR_TRUST0", &mut scp.initial_trust_radius),
        ("BAR_TOL", &mut scp.tolerance),
        ("BAR_LOITER", &mut scp.loiter_weight),
        ("BAR_ETOL", &mut scp.early_tolerance),
        ("BAR_LMARGIN", &mut scp.length_margin),
        ("BAR_POLISH", &mut scp.polish_below),
        ("BAR_PTRUST", &mut scp.polish_trust),
    ];
    for (key, field) in real {
        if let Some(v) = get(key) {
            *field = v;
        }
    }
    let counts: [(&str, &mut usize); 4] = [
        ("BAR_NODES", &mut scp.quadrature_nodes),
        ("BAR_STALL", &mut scp.stall_steps),
        ("BAR_EARLY", &mut scp.early_accept_after),
        ("BAR_ITERS", &mut scp.max_iterations),
    ];
    for (key, field) in counts {
        if let Some(v) = get(key) {
            *field = v as usize;
        }
    }
}
