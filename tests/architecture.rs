//! docs/architecture.md is true to the code: its table of workspace crates and the arrows between
//! them equal what `cargo metadata` reads from the manifests, no crate under `shared/` has a
//! binary, and the rig-side binaries (plant process, recorder, bridge) link none of the
//! estimator's numerics (faer, realfft).

use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

/// This machine's target triple (`rustc -vV`): the platform whose dependencies are resolved.
fn host() -> String {
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let out = Command::new(rustc).arg("-vV").output().expect("rustc -vV runs");
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    text.lines().find_map(|l| l.strip_prefix("host: ")).expect("rustc -vV names the host").trim().to_string()
}

/// `cargo metadata` of the workspace, offline, resolved for this machine's platform only: what
/// the binaries built here link (the other platforms' crates need not be downloaded, and a
/// fresh machine has only what the build fetched).
fn metadata() -> Value {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--offline", "--filter-platform", &host()])
        .current_dir(root)
        .output()
        .expect("cargo metadata runs");
    assert!(out.status.success(), "cargo metadata failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("cargo metadata prints JSON")
}

/// Workspace packages: name -> (directory relative to the root, normal deps on workspace crates, has a bin).
fn workspace(meta: &Value) -> BTreeMap<String, (String, BTreeSet<String>, bool)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let members: BTreeSet<&str> =
        meta["workspace_members"].as_array().unwrap().iter().map(|m| m.as_str().unwrap()).collect();
    let packages = meta["packages"].as_array().unwrap();
    let names: BTreeSet<String> = packages
        .iter()
        .filter(|p| members.contains(p["id"].as_str().unwrap()))
        .map(|p| p["name"].as_str().unwrap().to_string())
        .collect();
    packages
        .iter()
        .filter(|p| members.contains(p["id"].as_str().unwrap()))
        .map(|p| {
            let manifest = Path::new(p["manifest_path"].as_str().unwrap());
            let dir = manifest.parent().unwrap().strip_prefix(root).unwrap().display().to_string();
            let dir = if dir.is_empty() { ".".to_string() } else { dir };
            let deps = p["dependencies"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|d| d["kind"].is_null() && names.contains(d["name"].as_str().unwrap()))
                .map(|d| d["name"].as_str().unwrap().to_string())
                .collect();
            let bin = p["targets"]
                .as_array()
                .unwrap()
                .iter()
                .any(|t| t["kind"].as_array().unwrap().iter().any(|k| k == "bin"));
            (p["name"].as_str().unwrap().to_string(), (dir, deps, bin))
        })
        .collect()
}

/// The rows of the crate table in docs/architecture.md: `| crate | dir | uses | role |`.
fn documented() -> BTreeMap<String, (String, BTreeSet<String>)> {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/architecture.md")).unwrap();
    let start = text.find("<!-- crates -->").expect("docs/architecture.md has its <!-- crates --> table");
    let end = text.find("<!-- crates end -->").expect("docs/architecture.md ends its crate table");
    text[start..end]
        .lines()
        .filter(|l| l.starts_with("| `"))
        .map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            let name = cells[1].trim_matches('`').to_string();
            let dir = cells[2].trim_matches('`').trim_end_matches('/').to_string();
            let uses = cells[3]
                .split(',')
                .map(|u| u.trim().trim_matches('`').to_string())
                .filter(|u| !u.is_empty() && u != "-")
                .map(|u| format!("rigloop-{u}"))
                .collect();
            (name, (dir, uses))
        })
        .collect()
}

#[test]
fn the_architecture_page_lists_every_crate_and_arrow_as_the_manifests_do() {
    let meta = metadata();
    let ws = workspace(&meta);
    let doc = documented();
    let ws_names: BTreeSet<&String> = ws.keys().collect();
    let doc_names: BTreeSet<&String> = doc.keys().collect();
    assert_eq!(doc_names, ws_names, "crates in docs/architecture.md vs the workspace");
    for (name, (dir, deps, _)) in &ws {
        let (ddir, ddeps) = &doc[name];
        assert_eq!(ddir, dir, "{name}: directory in docs/architecture.md");
        assert_eq!(ddeps, deps, "{name}: the crates it uses, docs/architecture.md vs its Cargo.toml");
    }
}

#[test]
fn shared_holds_libraries_only() {
    let ws = workspace(&metadata());
    for (name, (dir, _, bin)) in &ws {
        assert!(!(dir.starts_with("shared/") && *bin), "{name} ({dir}) is under shared/ but has a binary");
    }
}

#[test]
fn the_rig_side_links_none_of_the_estimators_numerics() {
    let meta = metadata();
    let nodes = meta["resolve"]["nodes"].as_array().unwrap();
    let by_id: BTreeMap<&str, &Value> = nodes.iter().map(|n| (n["id"].as_str().unwrap(), n)).collect();
    let name_of = |id: &str| -> String {
        meta["packages"].as_array().unwrap().iter().find(|p| p["id"] == id).unwrap()["name"]
            .as_str()
            .unwrap()
            .to_string()
    };
    for top in ["rigloop-plant-process", "rigloop-recorder", "rigloop-bridge"] {
        let id =
            meta["packages"].as_array().unwrap().iter().find(|p| p["name"] == top).unwrap()["id"].as_str().unwrap();
        let mut seen = BTreeSet::new();
        let mut todo = vec![id];
        while let Some(i) = todo.pop() {
            if !seen.insert(i) {
                continue;
            }
            for d in by_id[i]["deps"].as_array().unwrap() {
                if d["dep_kinds"].as_array().unwrap().iter().any(|k| k["kind"].is_null()) {
                    todo.push(d["pkg"].as_str().unwrap());
                }
            }
        }
        let linked: BTreeSet<String> = seen.iter().map(|i| name_of(i)).collect();
        for numeric in ["faer", "realfft", "rustfft", "rigloop-estimator"] {
            assert!(!linked.contains(numeric), "{top} links {numeric}");
        }
    }
}
