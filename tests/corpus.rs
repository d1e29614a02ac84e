//! A regression corpus of bad inputs (issue «Hardening»): each case runs the binary and must
//! exit non-zero with a message naming the input and the problem — never a panic (exit 101), a
//! signal or a hang — and must leave every input file byte-identical.
use super::util::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Runs the binary in the repository with a wall limit; `None` exit code = killed on timeout
/// or by a signal.
fn run_bounded(args: &[&str], limit: Duration) -> (Option<i32>, String, String, Duration) {
    let t0 = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_graspmap"))
        .args(args)
        .current_dir(repo())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    loop {
        if child.try_wait().unwrap().is_some() || t0.elapsed() > limit {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    if child.try_wait().unwrap().is_none() {
        let _ = child.kill();
    }
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        t0.elapsed(),
    )
}

/// Every file under `dirs` (recursively) with its bytes' hash.
fn snapshot(dirs: &[PathBuf]) -> BTreeMap<PathBuf, u64> {
    fn walk(d: &Path, out: &mut BTreeMap<PathBuf, u64>) {
        let Ok(rd) = std::fs::read_dir(d) else {
            return;
        };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if let Ok(b) = std::fs::read(&p) {
                out.insert(p, graspmap::math::fnv1a(&[b.as_slice()]));
            }
        }
    }
    let mut m = BTreeMap::new();
    for d in dirs {
        walk(d, &mut m);
    }
    m
}

struct Case {
    name: &'static str,
    args: Vec<String>,
    /// Substrings the error output must contain (the input named, the problem named).
    expect: Vec<String>,
}

fn case(name: &'static str, args: &[&str], expect: &[&str]) -> Case {
    case_owned(name, args.iter().map(|s| s.to_string()).collect(), expect)
}

fn case_owned(name: &'static str, args: Vec<String>, expect: &[&str]) -> Case {
    Case {
        name,
        args,
        expect: expect.iter().map(|s| s.to_string()).collect(),
    }
}

fn spec(d: &Path, file: &str, body: &str) -> String {
    write(d, file, body).to_string_lossy().into_owned()
}

#[test]
fn bad_inputs_get_clear_errors_no_panic_no_hang_no_changed_input() {
    let d = setup("corpus");
    let s = |p: &Path| p.to_string_lossy().into_owned();
    let tiny = r#"{"version":1,"name":"tiny","hands":["barrett"],"scenes":["pinch"],"rho_m":[],"hold_test":false}"#;
    let tiny_spec = spec(&d, "tiny.json", tiny);
    // Two shard folders of a one-trial sweep (shard 2 of 2 holds no trial).
    let shards: Vec<PathBuf> = (1..=2).map(|k| d.join(format!("shard{k}"))).collect();
    for (k, sh) in shards.iter().enumerate() {
        let (code, _, err, _) = run_bounded(
            &[
                "sweep",
                &tiny_spec,
                "--shard",
                &format!("{}/2", k + 1),
                "--out",
                &s(sh),
            ],
            Duration::from_secs(60),
        );
        assert_eq!(code, Some(0), "{err}");
    }
    // A shard folder holding a record of another configuration.
    let stale = d.join("stale");
    std::fs::create_dir_all(stale.join("trials")).unwrap();
    std::fs::copy(shards[0].join("sweep.json"), stale.join("sweep.json")).unwrap();
    for e in std::fs::read_dir(shards[0].join("trials"))
        .unwrap()
        .flatten()
    {
        let mut r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(e.path()).unwrap()).unwrap();
        r["config_hash"] = "0123456789abcdef".into();
        std::fs::write(stale.join("trials").join(e.file_name()), r.to_string()).unwrap();
    }
    // A log with one bit flipped inside its first chunk (MCAP record: op u8, length u64 LE).
    let log = std::fs::read_dir(shards[0].join("logs"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .expect("shard 1 wrote a log");
    let mut b = std::fs::read(&log).unwrap();
    let mut i = 8;
    while i + 9 <= b.len() {
        let len = u64::from_le_bytes(b[i + 1..i + 9].try_into().unwrap()) as usize;
        if b[i] == 0x06 {
            b[i + 9 + len / 2] ^= 0x10;
            break;
        }
        i += 9 + len;
    }
    std::fs::write(d.join("flipped.mcap"), &b).unwrap();
    // Images that cannot be a segmented hand, and a vision database with a zero HOG cell.
    image::GrayImage::from_pixel(1, 1, image::Luma([255]))
        .save(d.join("dot.png"))
        .unwrap();
    image::GrayImage::from_pixel(64, 64, image::Luma([255]))
        .save(d.join("white.png"))
        .unwrap();
    // Header: magic, version 1, dim 1, count 0, 32x32 px, cell 0, 9 bins, unsigned.
    let mut db = b"GMVISDB\0".to_vec();
    for v in [1u32, 1, 0, 32, 32, 0, 9, 0] {
        db.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(d.join("cell0.bin"), &db).unwrap();
    let db_ok = d.join("db.bin");
    let (code, _, err, _) = run_bounded(
        &[
            "vision",
            "build-db",
            "--per-grasp",
            "2",
            "--out",
            &s(&db_ok),
        ],
        Duration::from_secs(60),
    );
    assert_eq!(code, Some(0), "{err}");
    // A scene whose camera looks at its own position.
    let mut sc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(repo().join("scenes/pinch.json")).unwrap())
            .unwrap();
    sc["camera"]["look_at"] = sc["camera"]["position"].clone();
    let scenes = d.join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    std::fs::write(scenes.join("blind.json"), sc.to_string()).unwrap();
    let objects = d.join("objects");
    std::fs::create_dir_all(&objects).unwrap();
    for e in std::fs::read_dir(repo().join("objects")).unwrap().flatten() {
        std::fs::copy(e.path(), objects.join(e.file_name())).unwrap();
    }
    // URDFs: absurdly deep, beyond f32, inertia that is no rigid body.
    let inertial = |m: &str, i: &str| {
        format!(
            r#"<robot name="r"><link name="a"><inertial><mass value="{m}"/><inertia {i}/></inertial></link></robot>"#
        )
    };
    let unit_i = r#"ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0""#;
    write(
        &d,
        "deep.urdf",
        &format!(
            "<robot name=\"d\">{}{}</robot>",
            "<a>".repeat(100_000),
            "</a>".repeat(100_000)
        ),
    );
    write(&d, "f32.urdf", &inertial("1e39", unit_i));
    write(
        &d,
        "zero_inertia.urdf",
        &inertial("1", r#"ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0""#),
    );
    write(
        &d,
        "not_pd.urdf",
        &inertial("1", r#"ixx="1" iyy="1" izz="1" ixy="2" ixz="0" iyz="0""#),
    );
    write(
        &d,
        "huge_box.urdf",
        r#"<robot name="b"><link name="a"><collision><geometry><box size="1e300 1 1"/></geometry></collision></link></robot>"#,
    );
    // Scenes: an object 1 m under the table, a fixture file that does not exist.
    let mut below = sc.clone();
    below["object"]["pose"]["xyz"] = serde_json::json!([0.0, 0.0, -1.0]);
    below["camera"] = serde_json::from_str::<serde_json::Value>(
        &std::fs::read_to_string(repo().join("scenes/pinch.json")).unwrap(),
    )
    .unwrap()["camera"]
        .clone();
    std::fs::write(scenes.join("below.json"), below.to_string()).unwrap();
    let mut missing = below.clone();
    missing["object"]["pose"]["xyz"] = serde_json::json!([0.0, 0.0, 0.07]);
    missing["fixtures"][1]["urdf"] = "../objects/no_such_stand.urdf".into();
    std::fs::write(scenes.join("missing_fixture.json"), missing.to_string()).unwrap();
    write(
        &d,
        "huge_force.json",
        r#"{"version": 1, "fingers": [{"finger": "a", "contacts": [{"position": [0,0,0], "normal": [1,0,0], "force": 1e200}]}, {"finger": "b", "contacts": [{"position": [0.05,0,0], "normal": [-1,0,0], "force": 1e200}]}]}"#,
    );
    // The classes earlier tests check one by one, here too so the corpus is complete.
    write(&d, "malformed.urdf", "<robot name='x'><link");
    write(
        &d,
        "loop.urdf",
        r#"<robot name="l"><link name="a"/><link name="b"/><joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint><joint name="j2" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#,
    );
    write(&d, "nan_mass.urdf", &inertial("nan", unit_i));
    write(
        &d,
        "mesh.urdf",
        r#"<robot name="m"><link name="a"><collision><geometry><mesh filename="no_such.stl"/></geometry></collision></link></robot>"#,
    );
    std::fs::write(
        d.join("truncated.mcap"),
        &std::fs::read(&log).unwrap()[..5000],
    )
    .unwrap();
    write(&d, "empty.mcap", "");
    write(&d, "not_an_image.png", "hello");
    let sweep = |file: &str, body: &str| -> Vec<String> {
        vec![
            "sweep".into(),
            spec(&d, file, body),
            "--no-logs".into(),
            "--out".into(),
            s(&d.join(format!("out-{file}"))),
        ]
    };
    let cases = vec![
        Case {
            name: "a hand listed twice",
            args: sweep(
                "dup_hands.json",
                r#"{"version":1,"name":"d","hands":["barrett","barrett"],"scenes":["pinch"],"rho_m":[]}"#,
            ),
            expect: vec!["dup_hands.json".into(), "hands[0] and hands[1]".into()],
        },
        Case {
            name: "two rho values that round to one trial id",
            args: sweep(
                "dup_rho.json",
                r#"{"version":1,"name":"d","hands":["barrett"],"scenes":["pinch"],"rho_m":[0.05,0.0504]}"#,
            ),
            expect: vec!["dup_rho.json".into(), "rho_m[0]".into(), "rho_m[1]".into()],
        },
        Case {
            name: "four billion repeats (counted, not expanded)",
            args: sweep(
                "repeats.json",
                r#"{"version":1,"name":"d","hands":["barrett"],"scenes":["pinch"],"repeats":4294967295}"#,
            ),
            expect: vec!["repeats.json".into(), "max_trials".into()],
        },
        Case {
            name: "a repeat jitter of half a metre",
            args: sweep(
                "jitter.json",
                r#"{"version":1,"name":"d","hands":["barrett"],"scenes":["pinch"],"repeats":3,"repeat_jitter":{"position_m":0.5}}"#,
            ),
            expect: vec!["jitter.json".into(), "repeat_jitter.position_m".into()],
        },
        Case {
            name: "a repeat jitter with one repeat (nothing to jitter)",
            args: sweep(
                "jitter1.json",
                r#"{"version":1,"name":"d","hands":["barrett"],"scenes":["pinch"],"repeat_jitter":{"yaw_deg":1}}"#,
            ),
            expect: vec!["jitter1.json".into(), "repeats >= 2".into()],
        },
        Case {
            name: "a trillion random draws",
            args: sweep(
                "random.json",
                r#"{"version":1,"name":"d","hands":["barrett"],"scenes":["pinch"],"random":{"count":1000000000000,"rho_max_m":0.05}}"#,
            ),
            expect: vec!["random.json".into(), "max_trials".into()],
        },
        Case {
            name: "a sweep named ..",
            args: vec![
                "sweep".into(),
                spec(
                    &d,
                    "dotdot.json",
                    r#"{"version":1,"name":"..","hands":["barrett"],"scenes":["pinch"],"rho_m":[]}"#,
                ),
                "--no-logs".into(),
            ],
            expect: vec!["dotdot.json".into(), "not a folder name".into()],
        },
        Case {
            name: "rho 1e300",
            args: sweep(
                "rho_huge.json",
                r#"{"version":1,"name":"d","hands":["barrett"],"scenes":["pinch"],"rho_m":[1e300]}"#,
            ),
            expect: vec!["rho_huge.json".into(), "rho_m[0]".into()],
        },
        Case {
            name: "a million directions",
            args: sweep(
                "dirs.json",
                r#"{"version":1,"name":"d","hands":["barrett"],"scenes":["pinch"],"directions":1000000}"#,
            ),
            expect: vec!["dirs.json".into(), "directions".into()],
        },
        case(
            "an object error without units",
            &[
                "run",
                "--scene",
                "scenes/pinch.json",
                "--hand",
                "barrett",
                "--object-error",
                "5cm@60",
            ],
            &["5cm@60", "needs a unit"],
        ),
        case(
            "approach speed 0 (an endless approach)",
            &[
                "run",
                "--scene",
                "scenes/pinch.json",
                "--hand",
                "barrett",
                "--param",
                "speed_m_s=0",
            ],
            &["speed_m_s"],
        ),
        case(
            "lift speed 0",
            &[
                "run",
                "--scene",
                "scenes/pinch.json",
                "--hand",
                "barrett",
                "--param",
                "lift_speed_m_s=0",
            ],
            &["lift_speed_m_s"],
        ),
        case(
            "a hold of 1e9 s",
            &[
                "run",
                "--scene",
                "scenes/pinch.json",
                "--hand",
                "barrett",
                "--param",
                "hold_s=1e9",
            ],
            &["hold_s"],
        ),
        case(
            "a gap of 1e30 mm (once a panic in a motor constraint)",
            &[
                "close",
                "--hand",
                "barrett",
                "--preshape",
                "power",
                "--object",
                "objects/large_cylinder.urdf",
                "--gap-mm",
                "1e30",
            ],
            &["--gap-mm"],
        ),
        case(
            "an unknown hand",
            &["run", "--scene", "scenes/pinch.json", "--hand", "shadow"],
            &["shadow"],
        ),
        Case {
            name: "merge into one of its shards, spelled differently",
            args: vec![
                "merge".into(),
                s(&shards[0]),
                s(&shards[1]),
                "--out".into(),
                format!("{}/./", s(&shards[0])),
            ],
            expect: vec!["never overwritten".into()],
        },
        Case {
            name: "merge a record of another configuration",
            args: vec![
                "merge".into(),
                s(&stale),
                s(&shards[1]),
                "--out".into(),
                s(&d.join("merged")),
            ],
            expect: vec!["config_hash".into(), "0123456789abcdef".into()],
        },
        Case {
            name: "classify a 1x1 image",
            args: vec![
                "classify".into(),
                s(&d.join("dot.png")),
                "--db".into(),
                s(&db_ok),
            ],
            expect: vec!["dot.png".into(), "too small".into()],
        },
        Case {
            name: "classify an all-white image",
            args: vec![
                "classify".into(),
                s(&d.join("white.png")),
                "--db".into(),
                s(&db_ok),
            ],
            expect: vec!["white.png".into(), "foreground".into()],
        },
        Case {
            name: "a vision database with a zero HOG cell",
            args: vec![
                "vision".into(),
                "eval".into(),
                "--db".into(),
                s(&d.join("cell0.bin")),
            ],
            expect: vec!["cell0.bin".into(), "HOG cell 0".into()],
        },
        Case {
            name: "vision eval with --per-grasp 0",
            args: vec![
                "vision".into(),
                "eval".into(),
                "--db".into(),
                s(&d.join("cell0.bin")),
                "--per-grasp".into(),
                "0".into(),
            ],
            expect: vec!["--per-grasp".into()],
        },
        case_owned(
            "inspect a log with a flipped bit in a chunk",
            vec!["inspect".into(), s(&d.join("flipped.mcap"))],
            &["flipped.mcap", "CRC"],
        ),
        case_owned(
            "export a log with a flipped bit in a chunk",
            vec!["export".into(), s(&d.join("flipped.mcap"))],
            &["flipped.mcap", "CRC"],
        ),
        case_owned(
            "render a log with a flipped bit in a chunk",
            vec![
                "render".into(),
                s(&d.join("flipped.mcap")),
                "--out".into(),
                s(&d.join("flipped.png")),
            ],
            &["flipped.mcap", "CRC"],
        ),
        case_owned(
            "render an empty file",
            vec![
                "render".into(),
                s(&d.join("empty.mcap")),
                "--out".into(),
                s(&d.join("empty.png")),
            ],
            &["empty.mcap", "empty file"],
        ),
        case_owned(
            "a figure of a folder that is not a sweep",
            vec!["figure".into(), s(&d.join("no_such_sweep"))],
            &["no_such_sweep"],
        ),
        case_owned(
            "replay a log with a flipped bit in a chunk",
            vec![
                "replay".into(),
                s(&d.join("flipped.mcap")),
                "--verify".into(),
            ],
            &["flipped.mcap", "CRC"],
        ),
        case_owned(
            "a URDF nested 100 000 deep",
            vec!["validate".into(), s(&d.join("deep.urdf"))],
            &["deep.urdf", "nested"],
        ),
        case_owned(
            "a mass of 1e39 kg",
            vec!["validate".into(), s(&d.join("f32.urdf"))],
            &["f32.urdf", "link 'a'", "mass"],
        ),
        case_owned(
            "zero inertia with mass",
            vec!["validate".into(), s(&d.join("zero_inertia.urdf"))],
            &["zero_inertia.urdf", "positive definite"],
        ),
        case_owned(
            "an inertia that is not positive definite",
            vec!["validate".into(), s(&d.join("not_pd.urdf"))],
            &["not_pd.urdf", "positive definite"],
        ),
        case_owned(
            "a box of 1e300 m",
            vec!["validate".into(), s(&d.join("huge_box.urdf"))],
            &["huge_box.urdf", "box size"],
        ),
        case_owned(
            "an object 1 m under the table",
            vec!["validate".into(), s(&scenes.join("below.json"))],
            &["below.json", "object.pose", "rests on nothing"],
        ),
        case_owned(
            "a scene naming a missing fixture",
            vec!["validate".into(), s(&scenes.join("missing_fixture.json"))],
            &[
                "missing_fixture.json",
                "fixtures[1].urdf",
                "no_such_stand.urdf",
            ],
        ),
        case_owned(
            "classify without a database",
            vec![
                "classify".into(),
                s(&d.join("white.png")),
                "--db".into(),
                s(&d.join("no_db.bin")),
            ],
            &["no_db.bin", "vision build-db"],
        ),
        case_owned(
            "VF contacts with forces of 1e200 N",
            vec!["vf".into(), s(&d.join("huge_force.json"))],
            &["huge_force.json", "force", "out of range"],
        ),
        case_owned(
            "malformed XML",
            vec!["validate".into(), s(&d.join("malformed.urdf"))],
            &["malformed.urdf", "not valid URDF"],
        ),
        case_owned(
            "joints that form a loop",
            vec!["validate".into(), s(&d.join("loop.urdf"))],
            &["loop.urdf", "loop"],
        ),
        case_owned(
            "a NaN mass",
            vec!["validate".into(), s(&d.join("nan_mass.urdf"))],
            &["nan_mass.urdf", "mass"],
        ),
        case_owned(
            "a mesh that does not exist",
            vec!["validate".into(), s(&d.join("mesh.urdf"))],
            &["mesh.urdf", "no_such.stl"],
        ),
        case_owned(
            "a truncated log",
            vec!["inspect".into(), s(&d.join("truncated.mcap"))],
            &["truncated.mcap", "truncated"],
        ),
        case_owned(
            "an empty log",
            vec!["replay".into(), s(&d.join("empty.mcap"))],
            &["empty.mcap", "empty file"],
        ),
        case_owned(
            "a text file as an image",
            vec![
                "classify".into(),
                s(&d.join("not_an_image.png")),
                "--db".into(),
                s(&db_ok),
            ],
            &["not_an_image.png", "not a PNG/JPEG"],
        ),
        Case {
            name: "a sweep spec with an unknown field",
            args: sweep(
                "unknown_field.json",
                r#"{"version":1,"name":"d","hands":["barrett"],"scenes":["pinch"],"colour":1}"#,
            ),
            expect: vec!["unknown_field.json".into(), "unknown field `colour`".into()],
        },
        Case {
            name: "a sweep writing into the scenes folder it reads",
            args: vec![
                "sweep".into(),
                spec(
                    &d,
                    "into_scenes.json",
                    r#"{"version":1,"name":"d","hands":["barrett"],"scenes":["pinch"],"rho_m":[]}"#,
                ),
                "--no-logs".into(),
                "--out".into(),
                "scenes/../scenes/results".into(),
            ],
            expect: vec!["scenes/../scenes/results".into(), "reads its inputs".into()],
        },
        case(
            "a trial written into the hands folder",
            &[
                "run",
                "--scene",
                "scenes/pinch.json",
                "--hand",
                "barrett",
                "--out",
                "hands/trial",
            ],
            &["hands/trial", "reads its inputs"],
        ),
        case(
            "a vision database written into the human hand's folder",
            &[
                "vision",
                "build-db",
                "--per-grasp",
                "1",
                "--out",
                "hands/human/db.bin",
            ],
            &["hands/human/db.bin", "reads its inputs"],
        ),
        Case {
            name: "a camera looking at its own position",
            args: vec!["validate".into(), s(&scenes.join("blind.json"))],
            expect: vec!["blind.json".into(), "camera".into(), "look_at".into()],
        },
    ];
    let inputs = [
        d.clone(),
        repo().join("hands"),
        repo().join("scenes"),
        repo().join("objects"),
    ];
    let mut failures = Vec::new();
    for c in &cases {
        let before = snapshot(&inputs);
        let args: Vec<&str> = c.args.iter().map(|s| s.as_str()).collect();
        let (code, out, err, took) = run_bounded(&args, Duration::from_secs(20));
        let after = snapshot(&inputs);
        // Changed, removed or new files: a rejected command writes nothing among the inputs.
        let changed: Vec<&PathBuf> = before
            .iter()
            .filter(|(p, h)| after.get(*p) != Some(h))
            .map(|(p, _)| p)
            .chain(after.keys().filter(|p| !before.contains_key(*p)))
            .collect();
        let text = format!("{out}{err}");
        let why = match code {
            None => Some(format!("hung or killed by a signal after {took:?}")),
            Some(0) => Some("exit 0".into()),
            Some(101) => Some("panic (exit 101)".into()),
            _ if !changed.is_empty() => Some(format!("changed inputs {changed:?}")),
            _ => c
                .expect
                .iter()
                .find(|e| !text.contains(e.as_str()))
                .map(|e| format!("message lacks '{e}'")),
        };
        if let Some(w) = why {
            failures.push(format!("{}: {w}\n  {}", c.name, text.trim()));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[test]
fn too_many_threads_are_capped_and_an_empty_shard_is_named() {
    let d = setup("corpus_threads");
    let tiny = spec(
        &d,
        "tiny.json",
        r#"{"version":1,"name":"tiny","hands":["barrett"],"scenes":["pinch"],"rho_m":[],"hold_test":false}"#,
    );
    let (code, out, err, _) = run_bounded(
        &[
            "sweep",
            &tiny,
            "--threads",
            "100000",
            "--no-logs",
            "--out",
            &d.join("a").to_string_lossy(),
        ],
        Duration::from_secs(60),
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("capped to the") && out.contains("1 trials in this run"),
        "{out}{err}"
    );
    let (code, _, err, _) = run_bounded(
        &[
            "sweep",
            &tiny,
            "--shard",
            "2/100",
            "--no-logs",
            "--out",
            &d.join("b").to_string_lossy(),
        ],
        Duration::from_secs(60),
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("shard 2/100 holds no trials"), "{err}");
}

/// Every file of a sweep's output folder (records, logs, tables), by relative path.
fn sweep_outputs(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut m = BTreeMap::new();
    for sub in ["", "trials", "logs"] {
        let Ok(rd) = std::fs::read_dir(dir.join(sub)) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_file() {
                m.insert(
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    m
}

/// Kill safety, with real SIGKILLs: a sweep killed twice mid-run (once after its first record,
/// once after its third, so records and MCAP logs are being written) and resumed each time ends
/// byte-identical to an uninterrupted run, and leaves no file a later run would trust.
#[test]
fn sigkilled_sweep_resumes_to_byte_identical_results() {
    let d = setup("corpus_kill");
    let spec = spec(
        &d,
        "kill.json",
        r#"{"version":1,"name":"kill","hands":["barrett"],"scenes":["pinch","small_diameter"],"rho_m":[0.05],"directions":2,"hold_test":true}"#,
    );
    let (full, cut) = (d.join("full"), d.join("cut"));
    let args = |out: &Path, resume: bool| -> Vec<String> {
        let mut a = vec![
            "sweep".into(),
            spec.clone(),
            "--threads".into(),
            "2".into(),
            "--out".into(),
        ];
        a.push(out.to_string_lossy().into_owned());
        if resume {
            a.push("--resume".into());
        }
        a
    };
    let full_args = args(&full, false);
    let (code, _, err, _) = run_bounded(
        &full_args.iter().map(|s| s.as_str()).collect::<Vec<_>>(),
        Duration::from_secs(120),
    );
    assert_eq!(code, Some(0), "{err}");
    let records = |dir: &Path| {
        std::fs::read_dir(dir.join("trials"))
            .map(|rd| {
                rd.flatten()
                    .filter(|e| e.path().extension().is_some_and(|x| x == "json"))
                    .count()
            })
            .unwrap_or(0)
    };
    let mut kills = 0;
    for (i, kill_after) in [1usize, 3].into_iter().enumerate() {
        let mut child = Command::new(env!("CARGO_BIN_EXE_graspmap"))
            .args(args(&cut, i > 0))
            .current_dir(repo())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let t0 = Instant::now();
        while records(&cut) < kill_after && t0.elapsed() < Duration::from_secs(120) {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        child.wait().unwrap();
    }
    eprintln!("SIGKILLed {kills} times");
    assert!(kills >= 1, "the sweep finished before it could be killed");
    let resume_args = args(&cut, true);
    let (code, _, err, _) = run_bounded(
        &resume_args.iter().map(|s| s.as_str()).collect::<Vec<_>>(),
        Duration::from_secs(120),
    );
    assert_eq!(code, Some(0), "{err}");
    let (a, b) = (sweep_outputs(&full), sweep_outputs(&cut));
    let names = |m: &BTreeMap<PathBuf, Vec<u8>>| m.keys().cloned().collect::<Vec<_>>();
    // Temp files of a killed write may remain; nothing reads them (records and logs are renamed
    // into place only when complete).
    let trusted: Vec<PathBuf> = names(&b)
        .into_iter()
        .filter(|p| !p.to_string_lossy().ends_with(".tmp"))
        .collect();
    assert_eq!(
        names(&a),
        trusted,
        "the same files after {kills} kills and resumes"
    );
    for p in &trusted {
        assert!(
            a[p] == b[p],
            "{} differs after {kills} SIGKILLs and --resume",
            p.display()
        );
    }
}
