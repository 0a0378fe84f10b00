//! `iteration.channel_weights`: where the rig cannot match every channel (a quarter car's one
//! input against a target whose two channels no drive produces together), the correction is
//! the weighted least-squares one: the heavier channel is matched more closely, the other less.

mod support;
use support::{expect_bad, output, solo, stderr, tmp};

#[test]
fn the_heavier_channel_is_matched_more_closely_where_not_all_can_be() {
    let d = tmp("weights");
    // the quarter car's own target, its zu channel made 30 % larger: no drive gives both
    solo(&["--scenario", "thesis-2dof-lin"], &d.join("src"));
    let csv = d.join("target.csv");
    let o = output(&["convert", d.join("src/target.rsp").to_str().unwrap(), csv.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let mut edited = format!("{}\n", lines.next().unwrap());
    for l in lines {
        let cells: Vec<&str> = l.split(',').collect();
        let zu: f64 = cells[2].parse().unwrap();
        edited += &format!("{},{},{}\n", cells[0], cells[1], zu * 1.3);
    }
    let target = d.join("inconsistent.csv");
    std::fs::write(&target, edited).unwrap();
    let errors = |weights: &str, out: &str| -> (f64, f64) {
        let j = solo(
            &[
                "--scenario",
                "thesis-2dof-lin",
                "--target",
                target.to_str().unwrap(),
                "--set",
                &format!("iteration.channel_weights={weights}"),
            ],
            &d.join(out),
        );
        let e = j["error_pct"].as_array().unwrap();
        (e[0].as_f64().unwrap(), e[1].as_f64().unwrap())
    };
    let (z1, zu1) = errors("[1.0, 1.0]", "even");
    let (z2, zu2) = errors("[100.0, 1.0]", "z");
    let (z3, zu3) = errors("[1.0, 100.0]", "zu");
    assert!(z2 < z1 && z1 < z3, "z errors {z2} (z heavy) {z1} (even) {z3} (zu heavy)");
    assert!(zu3 < zu1 && zu1 < zu2, "zu errors {zu3} (zu heavy) {zu1} (even) {zu2} (z heavy)");
    // one weight per output, each positive
    let o = output(&[
        "solo",
        "--scenario",
        "thesis-2dof-lin",
        "--set",
        "iteration.channel_weights=[1.0]",
        "--out",
        d.join("a").to_str().unwrap(),
    ]);
    expect_bad(&o, &["iteration.channel_weights", "2 outputs"]);
    let o = output(&[
        "solo",
        "--scenario",
        "thesis-2dof-lin",
        "--set",
        "iteration.channel_weights=[1.0, -1.0]",
        "--out",
        d.join("b").to_str().unwrap(),
    ]);
    expect_bad(&o, &["iteration.channel_weights", "positive"]);
}
