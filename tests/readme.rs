//! README.md keeps the thesis table as `rigloop thesis --markdown` printed it; this test fails
//! when the committed table and the command disagree in iterations or status.

#[test]
fn readme_thesis_table_matches_the_command() {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let committed = rigloop::thesis::parse_markdown(&readme).expect("README.md lacks the thesis-table markers");
    let rows = rigloop::thesis::run_all(true, None).unwrap();
    let measured = rigloop::thesis::parse_markdown(&rigloop::thesis::markdown(&rows)).unwrap();
    assert_eq!(measured.len(), 14);
    assert_eq!(
        committed, measured,
        "README.md's thesis table is stale: regenerate it with `rigloop thesis --markdown` (scenario, iterations and status under both laws)"
    );
}
