//! The privacy masks in the scenario format, the model-fitting eavesdropper
//! and the privacy study (docs/privacy.md).

use nalgebra::DMatrix;
use paboc_observer::{Mask, MultiExpMask, secret_leader_mask};
use paboc_plant::Exosystem;
use paboc_sim::eavesdrop::models::{MaskModel, fit_leader};
use paboc_sim::eavesdrop::study::{StudyConfig, privacy_study};
use paboc_sim::scenario::{MaskKind, PAPER_TOML, Scenario};

/// The paper scenario with its `[masks.*]` tables replaced by `masks`.
fn with_masks(masks: &str) -> String {
    let start = PAPER_TOML.find("[masks.leader]").expect("leader mask");
    let end = PAPER_TOML.find("# EU-FDI").expect("attacks");
    format!("{}{masks}\n{}", &PAPER_TOML[..start], &PAPER_TOML[end..])
}

fn parse_err(masks: &str) -> paboc_sim::scenario::ScenarioError {
    Scenario::from_toml_str(&with_masks(masks), "t.toml").expect_err("must be rejected")
}

#[test]
fn mask_kinds_parse_and_bad_fields_are_named() {
    let s = Scenario::from_toml_str(
        &with_masks("[masks]\nkind = \"multi-exp\"\nkey = 5\nterms = 2\n"),
        "t.toml",
    )
    .expect("valid");
    assert_eq!(
        s.masking.kind,
        MaskKind::MultiExp {
            terms: 2,
            rate_min: 0.2,
            rate_max: 0.8
        }
    );
    assert_eq!(s.masking.key, 5);
    assert!(s.leader_mask.is_none());
    let (lm, fm) = s.agent_masks().expect("masks").expect("per agent");
    assert_eq!((lm.len(), fm.len()), (3, 6));

    let e = parse_err("[masks]\nkind = \"secret\"\nkey = 1\n");
    assert_eq!(e.field, "masks.kind");
    assert!(e.line > 0, "{e}");
    let e = parse_err("[masks]\nkind = \"dp-laplace\"\nkey = 1\nterms = 3\n");
    assert_eq!(e.field, "masks.terms");
    let e = parse_err("[masks]\nkind = \"dp-gaussian\"\n");
    assert_eq!(e.field, "masks.key");
    let e = parse_err("[masks]\nkind = \"dp-gaussian\"\nkey = 1\ndp_delta = 2.0\n");
    assert_eq!(e.field, "masks.dp_delta");
    let e = parse_err(
        "[masks]\nkind = \"paper-secret\"\nkey = 1\n[masks.leader]\nphi = 0.5\nsigma = 0.3\ndelta = 0.3\noffset = [1.0, -1.0]\n",
    );
    assert_eq!(e.field, "masks.leader");
    let e = parse_err("[masks]\nkind = \"multi-exp\"\nkey = 1\nrate_min = 0.5\nrate_max = 0.1\n");
    assert_eq!(e.field, "masks.rate_max");
    // The embedded paper scenario is kind `paper` with its two masks.
    let p = Scenario::paper();
    assert_eq!(p.masking.kind, MaskKind::Paper);
    assert!(p.agent_masks().expect("ok").is_none());
}

/// Synthetic leader transmissions h(t) = mask(t, e^{St}x0) on 0..T.
fn synthetic(
    mask: &dyn Mask,
    x0: &[f64],
    t_end: f64,
) -> (Vec<f64>, Vec<DMatrix<f64>>, Vec<Vec<f64>>) {
    let s = DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 1.0, 0.0]);
    let exo = Exosystem::new(s, DMatrix::identity(2, 2)).expect("exo");
    let times: Vec<f64> = (0..=200).map(|k| k as f64 * t_end / 200.0).collect();
    let phis: Vec<DMatrix<f64>> = times
        .iter()
        .map(|&t| exo.transition(t).expect("phi"))
        .collect();
    let data = times
        .iter()
        .zip(&phis)
        .map(|(&t, p)| {
            let x = p * nalgebra::DVector::from_column_slice(x0);
            let mut h = vec![0.0; 2];
            mask.apply(t, x.as_slice(), 0.0, &mut h).expect("apply");
            h
        })
        .collect();
    (times, phis, data)
}

fn simple(phis: &[DMatrix<f64>], data: &[Vec<f64>]) -> Vec<f64> {
    let back = phis
        .last()
        .expect("phi")
        .clone()
        .try_inverse()
        .expect("inv");
    let h = nalgebra::DVector::from_column_slice(data.last().expect("h"));
    (back * h).as_slice().to_vec()
}

/// The attack is strong enough: with the parameters public it recovers
/// x_r(0) to round-off (< 1e-9 relative), and with the paper's form secret it
/// still breaks the paper's mask from a 10 s window (< 1e-5 relative, full
/// rank), as docs/privacy.md reports.
#[test]
fn model_fit_breaks_the_paper_mask_public_and_secret() {
    let x0 = [0.7, -0.4];
    let m = secret_leader_mask(99, 7, 2).expect("mask");
    let (times, phis, data) = synthetic(&m, &x0, 10.0);
    let public = MaskModel::PaperPublic {
        phi: m.phi(),
        sigma: m.sigma(),
        delta: m.delta(),
        offset: m.offset().to_vec(),
    };
    let sx = simple(&phis, &data);
    let f = fit_leader(&public, &phis, &times, &data, &sx, 0, 1, 100).expect("fit");
    let err = ((f.x0[0] - x0[0]).powi(2) + (f.x0[1] - x0[1]).powi(2)).sqrt() / 0.806;
    assert!(err < 1e-9, "public: {err}");
    let f = fit_leader(
        &MaskModel::PaperSecret,
        &phis,
        &times,
        &data,
        &sx,
        4,
        2,
        300,
    )
    .expect("fit");
    let err = ((f.x0[0] - x0[0]).powi(2) + (f.x0[1] - x0[1]).powi(2)).sqrt() / 0.806;
    assert!(err < 1e-5, "secret: {err}, cost {}", f.fit.cost);
    assert_eq!(f.fit.identifiability.rank, f.fit.identifiability.n_params);
    // The naive estimate is far worse at the same window.
    let naive = ((sx[0] - x0[0]).powi(2) + (sx[1] - x0[1]).powi(2)).sqrt() / 0.806;
    assert!(naive > 1e-3, "naive {naive}");
}

/// With the multi-exp mask's terms public the fit is linear in x_r(0) and
/// exact: the model (not the optimiser) is what protects it.
#[test]
fn model_fit_recovers_x0_under_multi_exp_when_terms_are_known() {
    let x0 = [1.0, 0.3];
    let m = MultiExpMask::secret(5, 8, 2, 3, 0.2, 0.8).expect("mask");
    let (times, phis, data) = synthetic(&m, &x0, 5.0);
    // Subtract the known offset: the eavesdropper that knows the terms sees
    // e^{St}x0, which the unmasked model fits.
    let clean: Vec<Vec<f64>> = times
        .iter()
        .zip(&data)
        .map(|(&t, h)| vec![h[0] - m.offset(t, 0), h[1] - m.offset(t, 1)])
        .collect();
    let sx = simple(&phis, &clean);
    let f = fit_leader(&MaskModel::None, &phis, &times, &clean, &sx, 0, 1, 50).expect("fit");
    assert!((f.x0[0] - x0[0]).abs() < 1e-9 && (f.x0[1] - x0[1]).abs() < 1e-9);
}

/// The study table is reproducible (same seed and key → the same numbers,
/// bit for bit) on a shortened horizon, and sane: unmasked data disclose
/// x_r(0) and ζ_j(0) at once (naive leader error < 1e-6; the follower
/// forward model recovers ζ_j(0) to < 1e-2).
#[test]
fn study_is_reproducible_on_a_short_horizon() {
    let s = Scenario::paper();
    let designs = paboc_sim::design::design_all(&s).expect("designs");
    let cfg = StudyConfig {
        kinds: vec!["none".into(), "paper-secret".into(), "dp-laplace".into()],
        horizon: 2.0,
        leader_windows: vec![1.0, 2.0],
        follower_windows: vec![1.0, 2.0],
        restarts: 1,
        max_samples: 60,
        max_iter: 40,
        containment_window: (1.0, 2.0),
        ..StudyConfig::default()
    };
    let a = privacy_study(&s, &designs, &cfg, &mut |_| {}).expect("study");
    let b = privacy_study(&s, &designs, &cfg, &mut |_| {}).expect("study");
    assert_eq!(a.rows, b.rows);
    assert_eq!(a.markdown(), b.markdown());
    assert_eq!(a.rows.len(), 6);
    let none_naive = &a.rows[0];
    assert!(none_naive.leader_error_end < 1e-6, "{none_naive:?}");
    assert_eq!(none_naive.follower_error_end, 0.0);
    let none_fit = &a.rows[1];
    assert!(none_fit.follower_error_end < 1e-2, "{none_fit:?}");
    // A different key changes the secret masks and hence the numbers.
    let c = privacy_study(
        &s,
        &designs,
        &StudyConfig {
            key: cfg.key + 1,
            kinds: vec!["paper-secret".into()],
            ..cfg.clone()
        },
        &mut |_| {},
    )
    .expect("study");
    assert_ne!(c.rows[0], a.rows[2]);
    // The DP mask states its budget.
    let dp = a
        .runs
        .iter()
        .find(|r| r.mask == "dp-laplace")
        .expect("dp run");
    let (e1, e2) = dp.epsilon.expect("budget");
    assert!(e1 > 0.0 && e2 > e1, "{e1} {e2}");
}
