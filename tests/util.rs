//! Shared helpers: repository paths, temp dirs, tolerance asserts.
#![allow(dead_code)]
use std::path::{Path, PathBuf};

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn hand_dir(name: &str) -> PathBuf {
    repo().join("hands").join(name)
}

pub fn load_hand(name: &str) -> graspmap::model::HandModel {
    graspmap::model::HandModel::load(&hand_dir(name)).unwrap_or_else(|e| panic!("{e}"))
}

/// The shipped hands and scenes a test names, loaded from the repository.
pub fn repo_models(hands: &[String], scenes: &[String]) -> graspmap::model::Models {
    graspmap::model::Models::load(&repo().join("hands"), &repo().join("scenes"), hands, scenes)
        .unwrap_or_else(|e| panic!("{e}"))
}

/// A fresh, empty directory for one test.
pub fn setup(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("graspmap-test-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Copies a shipped hand folder into `dir` so a test can break one file.
pub fn copy_hand(name: &str, dir: &Path) -> PathBuf {
    let dst = dir.join(name);
    std::fs::create_dir_all(&dst).unwrap();
    for e in std::fs::read_dir(hand_dir(name)).unwrap() {
        let e = e.unwrap();
        if e.path().is_file() {
            std::fs::copy(e.path(), dst.join(e.file_name())).unwrap();
        }
    }
    dst
}

pub fn assert_close(a: f32, b: f32, tol: f32, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tol {tol})");
}

/// Runs the sweep spec `text` into `out` (repository hands and scenes, 2 threads, no progress).
pub fn run_small_sweep(text: &str, out: &Path, logs: bool) {
    let spec = graspmap::sweep::SweepSpec::parse(text, Path::new("test.json")).unwrap();
    graspmap::sweep::run_sweep(&graspmap::sweep::SweepConfig {
        spec,
        hands_dir: repo().join("hands"),
        scenes_dir: repo().join("scenes"),
        out: out.to_path_buf(),
        threads: 2,
        shard: None,
        resume: false,
        logs,
        progress: graspmap::sweep::run::Progress::Off,
    })
    .unwrap();
}

/// The perfect-data rows of the committed results/default/trials.csv (which
/// `trial::default_results_regenerate_byte_identically` pins to what the code computes), with
/// the header to find columns by name. Tests of what the default sweep came to read it here
/// instead of simulating its trials a second time.
pub struct DefaultPerfectData {
    head: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl DefaultPerfectData {
    pub fn read() -> Self {
        let csv = std::fs::read_to_string(repo().join("results/default/trials.csv")).unwrap();
        let mut lines = csv.lines();
        let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
        let cond = head.iter().position(|h| h == "condition").unwrap();
        let rows = lines
            .map(|l| l.split(',').map(String::from).collect::<Vec<_>>())
            .filter(|r| r[cond] == "none")
            .collect();
        DefaultPerfectData { head, rows }
    }

    /// The cell of `row` in the column named `name`.
    pub fn at<'a>(&self, row: &'a [String], name: &str) -> &'a str {
        let i = self.head.iter().position(|h| h == name);
        &row[i.unwrap_or_else(|| panic!("trials.csv has no column {name}"))]
    }
}
