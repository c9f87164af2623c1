//! `paboc microgrid`: outputs and exit codes.

mod common;
use common::{paboc, stdout_ok};

#[test]
fn microgrid_proposed_writes_outputs_and_rejects_bad_input() {
    let dir = std::env::temp_dir().join(format!("paboc-mg-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = paboc()
        .args([
            "microgrid",
            "--controller",
            "proposed",
            "--no-figures",
            "--out",
        ])
        .arg(&dir)
        .output()
        .expect("runs");
    let text = stdout_ok(&out);
    assert!(text.contains("proposed (attacked): completed"), "{text}");
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory.csv");
    assert!(csv.starts_with("t,v_1,v_2,v_3,v_4,i_1,i_2,i_3,i_4,vbar_1,vbar_2,vbar_3,vbar_4\n"));
    assert!(dir.join("summary.json").is_file() && dir.join("run.mcap").is_file());
    let sec = std::fs::read_to_string(dir.join("secondary.csv")).expect("secondary.csv");
    assert!(
        sec.starts_with("t,theta_1,theta_2,theta_3,theta_4,rho_hat_1,"),
        "{sec:.80}"
    );
    assert_eq!(sec.lines().count(), csv.lines().count());

    let bad = dir.join("bad.toml");
    let src = paboc_sim::microgrid::MICROGRID_TOML.replace("t_end = 20.0", "t_end = -1.0");
    std::fs::write(&bad, src).expect("write");
    let out = paboc().arg("microgrid").arg(&bad).output().expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("simulation.t_end"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
