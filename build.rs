//! Records which commit of the code and models a binary was built from, for report.md, the MCAP
//! logs' metadata and `graspmap --version` (`GRASPMAP_GIT_COMMIT`).
//!
//! The commit named is the latest one that changed what a run computes — the code, the vendored
//! Rapier, the embedded sweep specs and schemas, the hands, scenes and objects — not HEAD: a
//! commit that only regenerates `results/` or edits docs leaves it alone, so results made after
//! the last such change name it and the main job in a fresh clone rewrites them byte for byte.
//! Uncommitted changes to those paths add `+modified`. Outside a git checkout (a source tarball) nothing is recorded, unless
//! `GRASPMAP_GIT_COMMIT` is set in the build's environment, which always wins.

use std::process::Command;

/// What a run computes from; data folders are also fingerprinted by the configuration hash.
const TRACKED: [&str; 10] = [
    "src",
    "vendor",
    "build.rs",
    "Cargo.toml",
    "Cargo.lock",
    "sweeps",
    "docs/schemas",
    "hands",
    "scenes",
    "objects",
];

fn git(args: &[&str]) -> Option<String> {
    // No optional locks: `git status` would otherwise refresh the index, which is watched.
    let out = Command::new("git")
        .arg("--no-optional-locks")
        .args(args)
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    Some(String::from_utf8(out.stdout).ok()?.trim().to_string())
}

fn main() {
    println!("cargo:rerun-if-env-changed=GRASPMAP_GIT_COMMIT");
    for p in TRACKED {
        println!("cargo:rerun-if-changed={p}");
    }
    println!(
        "cargo:rustc-env=GRASPMAP_PROVENANCE_PATHS={}",
        TRACKED.join(" ")
    );
    let version = std::env::var("CARGO_PKG_VERSION").unwrap_or_default();
    let commit = std::env::var("GRASPMAP_GIT_COMMIT")
        .ok()
        .filter(|c| !c.is_empty())
        .or_else(source_commit);
    // `graspmap --version`.
    let long = match &commit {
        Some(c) => format!("{version} (commit {c})"),
        None => version,
    };
    println!("cargo:rustc-env=GRASPMAP_LONG_VERSION={long}");
    if let Some(c) = commit {
        println!("cargo:rustc-env=GRASPMAP_GIT_COMMIT={c}");
    }
}

/// The latest commit of the tracked paths in this package's own checkout, `+modified` when
/// they have uncommitted changes.
fn source_commit() -> Option<String> {
    // Only a checkout of this package itself (not some enclosing repository).
    let manifest = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_default();
    let top = git(&["-C", &manifest, "rev-parse", "--show-toplevel"])?;
    if std::fs::canonicalize(&top).ok() != std::fs::canonicalize(&manifest).ok() {
        return None;
    }
    // A commit, a checkout or a staged change moves one of these.
    for f in ["HEAD", "logs/HEAD", "index"] {
        if let Some(p) = git(&["-C", &manifest, "rev-parse", "--git-path", f]) {
            let p = std::path::Path::new(&manifest).join(p);
            if p.exists() {
                println!("cargo:rerun-if-changed={}", p.display());
            }
        }
    }
    let mut log = vec![
        "-C",
        &manifest,
        "log",
        "-1",
        "--format=%h",
        "--abbrev=12",
        "--",
    ];
    log.extend(TRACKED);
    let commit = git(&log).filter(|c| !c.is_empty())?;
    let mut status = vec![
        "-C",
        &manifest,
        "status",
        "--porcelain",
        "--untracked-files=no",
        "--",
    ];
    status.extend(TRACKED);
    let modified = git(&status).is_some_and(|s| !s.is_empty());
    let suffix = if modified { "+modified" } else { "" };
    Some(format!("{commit}{suffix}"))
}
