//! Records that must not drift: a short run of each setup in lockstep gives, bit for bit, the
//! report stored in tests/golden/ (timing aside). A refactor changes no record; a change that
//! means to (a fix of a wrong value, a new default) rewrites the files with
//! `GANNET_BLESS=1 cargo test --release -p gannet --test golden` and says why in its commit.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn golden(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/golden/{name}.json"))
}

/// `gannet up --no-bus ARGS` in a folder of its own; the report without its timing.
fn report(name: &str, args: &[&str]) -> serde_json::Value {
    let dir = std::env::temp_dir().join(format!("gannet-golden-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_gannet"))
        .args(["up", "--no-bus", "--quiet", "--out", "run"])
        .args(args)
        .current_dir(&dir)
        .output()
        .expect("gannet runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(dir.join("run/report.json")).unwrap();
    let mut r: serde_json::Value = serde_json::from_str(&text).unwrap();
    let o = r.as_object_mut().unwrap();
    o.remove("timing");
    o.remove("wall_s");
    std::fs::remove_dir_all(&dir).ok();
    r
}

fn check(name: &str, args: &[&str]) {
    let got = report(name, args);
    let path = golden(name);
    if std::env::var_os("GANNET_BLESS").is_some() {
        std::fs::write(&path, serde_json::to_string_pretty(&got).unwrap() + "\n").unwrap();
        eprintln!("blessed {}", path.display());
        return;
    }
    let want: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    for (k, v) in want.as_object().unwrap() {
        assert_eq!(
            got.get(k),
            Some(v),
            "{name}: `{k}` differs from {} (GANNET_BLESS=1 rewrites it; say why)",
            path.display()
        );
    }
    assert_eq!(got, want, "{name}: the report has other fields");
}

#[test]
fn a_reaching_run_gives_its_golden_report() {
    check(
        "reach",
        &[
            "--seed",
            "1",
            "--goals",
            "60",
            "--rotate-camera-at",
            "40",
            "--set",
            "reach.experiment.oracle_goals=10",
        ],
    );
}

#[test]
fn a_landing_run_gives_its_golden_report() {
    check("land", &["--setup", "land", "--seed", "1", "--goals", "20"]);
}
