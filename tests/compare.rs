//! `graspmap compare`: hands ranked per grasp and condition by what their trials measured.
use super::util::*;

#[test]
fn compare_ranks_the_hands_by_their_scored_vf_errors() {
    let d = setup("compare");
    let text = r#"{"version": 1, "name": "cmp", "hands": ["barrett", "karlsruhe", "franka", "allegro"], "scenes": ["small_diameter", "power_sphere"], "rho_m": [], "seed": 1}"#;
    let out = d.join("out");
    run_small_sweep(text, &out, false);
    let records = graspmap::sweep::compare::read_records(&out).unwrap();
    assert_eq!(records.len(), 8, "four hands × two scenes");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_graspmap"))
        .args(["compare", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    let svg = std::fs::read_to_string(out.join("compare.svg")).unwrap();
    for h in ["barrett", "karlsruhe", "franka", "allegro"] {
        assert!(svg.contains(h), "{h} in the figure's legend");
    }
    // Per grasp, the table's rank order is the order of the records' position errors (scored
    // first, unscored last).
    for grasp in [2u8, 10] {
        let mut want: Vec<(bool, f64, String)> = records
            .iter()
            .filter(|r| r.grasp == grasp)
            .map(|r| {
                (
                    r.position_error_mm.is_none(),
                    r.position_error_mm.unwrap_or(f64::INFINITY),
                    r.plan.hand.clone(),
                )
            })
            .collect();
        want.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)).then(a.2.cmp(&b.2)));
        let section = &md[md.find("## Condition `none`").unwrap()..];
        let got: Vec<String> = section
            .lines()
            .filter(|l| l.starts_with(&format!("| {grasp} ")))
            .map(|l| l.split('|').nth(3).unwrap().trim().to_string())
            .collect();
        let want: Vec<String> = want.into_iter().map(|w| w.2).collect();
        assert_eq!(got, want, "grasp {grasp}");
        // Each row's ε is its trial's (one trial per group here), "none touched" for a miss;
        // the best-quality table names the hand with the largest ε.
        let mut best: Option<(f64, String)> = None;
        for r in records.iter().filter(|r| r.grasp == grasp) {
            let line = section
                .lines()
                .find(|l| {
                    l.starts_with(&format!("| {grasp} "))
                        && l.split('|').nth(3).unwrap().trim() == r.plan.hand
                })
                .unwrap();
            let eps_cell = line.split('|').nth(10).unwrap().trim().to_string();
            if matches!(
                r.outcome,
                graspmap::trial::Outcome::Missed | graspmap::trial::Outcome::PushedAway
            ) {
                assert!(eps_cell.contains("none touched"), "{line}");
            } else {
                let e = r.epsilon.expect("a touched trial has a quality score");
                assert_eq!(
                    eps_cell,
                    format!("{} (1)", graspmap::sweep::compare::fmt_eps(e)),
                    "{line}"
                );
                if e > 0.0 && best.as_ref().is_none_or(|b| e > b.0) {
                    best = Some((e, r.plan.hand.clone()));
                }
            }
        }
        let table =
            &md[md.find("## Best grasp quality").unwrap()..md.find("## Condition").unwrap()];
        let row = table
            .lines()
            .find(|l| l.starts_with(&format!("| {grasp} ")))
            .unwrap();
        match best {
            Some((e, h)) => assert!(
                row.contains(&format!(
                    "{h} (ε {}, n = 1)",
                    graspmap::sweep::compare::fmt_eps(e)
                )),
                "{row}"
            ),
            None => assert!(row.contains("none in force closure"), "{row}"),
        }
    }
    // No records: a clear error.
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_graspmap"))
        .args(["compare", empty.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("empty/trials"));
}
