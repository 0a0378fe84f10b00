//! `report.html`, checked in a real browser: a `solo` campaign writes it, headless Chromium
//! renders it (`--dump-dom`), and the rendered DOM must hold the durability table with one row
//! per channel, the inline SVG figures and no external resource. Without /usr/bin/chromium the
//! browser half is skipped (said on stderr), unless CI is set: then a missing browser fails.

mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const CHROMIUM: &str = "/usr/bin/chromium";

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rigloop-report-html-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Headless Chromium on `page` with `extra` arguments; stdout, killed after 120 s.
fn chromium(page: &Path, profile: &Path, extra: &[&str]) -> String {
    let mut child = Command::new(CHROMIUM)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(format!("file://{}", page.display()))
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start chromium");
    let mut stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut stdout, &mut s).ok();
        s
    });
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium did not finish within 120 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    reader.join().unwrap()
}

fn check_page(html: &str, channels: usize, what: &str) {
    assert!(html.contains("id=\"durability-table\""), "{what}: no durability table");
    let rows = html.matches("class=\"channel-row\"").count();
    assert_eq!(rows, channels, "{what}: one table row per channel");
    // Convergence, three per channel (PSD, crossings, rainflow), one drive per input at least.
    let figures = html.matches("<svg").count();
    assert!(figures > 3 * channels + 1, "{what}: only {figures} inline SVG figures");
    for external in ["src=\"http", "href=\"http", "<script", "<link", "@import", "url("] {
        assert!(!html.contains(external), "{what}: holds an external resource or script ({external})");
    }
    for section in ["id=\"campaign\"", "id=\"convergence\"", "id=\"durability\"", "id=\"channels\"", "id=\"drive\""] {
        assert!(html.contains(section), "{what}: no section {section}");
    }
}

#[test]
fn report_html_renders_in_a_browser() {
    let out = tmp("solo");
    let o = Command::new(env!("CARGO_BIN_EXE_rigloop"))
        .args(["solo", "--scenario", "thesis-2dof-nl", "--quiet", "--json", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(matches!(o.status.code(), Some(0 | 1)), "solo failed: {}", support::stderr(&o));
    let summary = support::json(&o);
    let channels = summary["error_pct"].as_array().unwrap().len();
    assert!(channels >= 1);
    let page = out.join("report.html").canonicalize().expect("solo writes report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    check_page(&html, channels, "report.html");

    // `rigloop report` rewrites it and lists it.
    let o = Command::new(env!("CARGO_BIN_EXE_rigloop")).arg("report").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", support::stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).lines().any(|l| l.ends_with("report.html")));

    if !Path::new(CHROMIUM).exists() {
        assert!(std::env::var_os("CI").is_none(), "CI is set but {CHROMIUM} is missing: install chromium");
        eprintln!("report_html: {CHROMIUM} not found, skipped the browser half (the file itself was checked)");
        let _ = std::fs::remove_dir_all(&out);
        return;
    }
    let profile = tmp("profile");
    let dom = chromium(&page, &profile, &["--dump-dom"]);
    assert!(dom.contains("<body"), "chromium printed no DOM: {dom:.200}");
    check_page(&dom, channels, "the rendered DOM");
    let _ = std::fs::remove_dir_all(&profile);
    let _ = std::fs::remove_dir_all(&out);
}
