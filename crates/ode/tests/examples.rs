//! Runs the checks of the examples (`examples/robertson.rs`, `examples/van_der_pol.rs`) by
//! including their source: the same functions, the same known solutions.

#[path = "../examples/robertson.rs"]
mod robertson;
#[path = "../examples/van_der_pol.rs"]
mod van_der_pol;

use paboc_ode::RosenbrockScheme;

#[test]
fn robertson_matches_the_reference_at_t40() {
    for scheme in [RosenbrockScheme::Ros34pw2, RosenbrockScheme::Rodas4] {
        let (y, stats) = robertson::solve(scheme).unwrap();
        let (rel, mass) = robertson::check(&y);
        assert!(rel <= 1e-5, "{scheme:?}: relative error {rel:e}, y = {y:?}");
        assert!(mass <= 1e-12, "{scheme:?}: mass defect {mass:e}");
        assert!(stats.steps < 5000, "{scheme:?}: {stats:?}");
    }
}

#[test]
fn van_der_pol_period_matches_the_asymptotic_expansion() {
    let mu = 1000.0;
    let expected = van_der_pol::asymptotic_period(mu);
    assert!((expected - 1614.40).abs() < 0.01, "{expected}");
    let (c, _) = van_der_pol::downward_crossings(mu, 3.2 * expected).unwrap();
    assert!(c.len() >= 3, "{c:?}");
    for w in c.windows(2) {
        let p = w[1] - w[0];
        assert!(
            ((p - expected) / expected).abs() < 1e-3,
            "period {p} vs {expected}"
        );
    }
}
