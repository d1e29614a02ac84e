//! Pictures of trials: a rendered frame shows the object and each finger where forward
//! kinematics puts them and the force arrows at the logged contacts; renders are byte-identical;
//! the hands × grasps figure has a filled cell per hand and grasp; report.html is self-contained
//! with one row, one strip and one replay command per trial.
use super::util::*;
use graspmap::execute::{ObjectError, TrialSpec};
use graspmap::log::LogMeta;
use graspmap::math::{Pose, Quat, Vec3};
use graspmap::model::Models;
use graspmap::render::trial::{link_colour, FINGERS, FORCE, OBJECT};
use graspmap::render::{draw, LoggedTrial, RgbImage};
use graspmap::replay::parse_log;
use graspmap::trial::{Params, TrialOutcome};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Barrett × large diameter, perfect data: the trial, its log and the models.
fn trial() -> &'static (Models, TrialOutcome, Vec<u8>) {
    static T: OnceLock<(Models, TrialOutcome, Vec<u8>)> = OnceLock::new();
    T.get_or_init(|| {
        let models = repo_models(&["barrett".to_string()], &["large_diameter".to_string()]);
        let spec = TrialSpec::single("barrett", "large_diameter", ObjectError::NONE, 0, true);
        let out = graspmap::trial::run(&models, &spec, &Params::default()).unwrap();
        let bytes = graspmap::log::write(&out, &models, &LogMeta::default()).unwrap();
        (models, out, bytes)
    })
}

fn logged() -> LoggedTrial {
    let (_, _, bytes) = trial();
    LoggedTrial::from_log(&parse_log(bytes, Path::new("barrett_ld.mcap")).unwrap()).unwrap()
}

/// Whether pixel `px` is colour `c` under some shading factor (the renderer scales colours).
fn is_colour(px: [u8; 3], c: [f32; 3]) -> bool {
    let p = px.map(|v| v as f32 / 255.0);
    let k = (p[0] * c[0] + p[1] * c[1] + p[2] * c[2]) / (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    k > 0.2 && (0..3).all(|i| (p[i] - k * c[i]).abs() < 0.025)
}

fn near(img: &RgbImage, x: f32, y: f32, r: i32, c: [f32; 3]) -> bool {
    (-r..=r).any(|dy| {
        (-r..=r).any(|dx| {
            let (px, py) = (x as i32 + dx, y as i32 + dy);
            px >= 0
                && py >= 0
                && (px as usize) < img.width
                && (py as usize) < img.height
                && is_colour(img.at(px as usize, py as usize), c)
        })
    })
}

#[test]
fn a_rendered_frame_shows_the_object_and_each_finger_where_forward_kinematics_puts_them() {
    let (models, out, _) = trial();
    let hand = models.hand("barrett").unwrap();
    let t = out.trial.as_ref().unwrap();
    let lt = logged();
    let start = lt.key_frame("start").unwrap();
    let cam = lt.camera_for(std::slice::from_ref(&start), 320, 240);
    let img = lt.draw(&start, &cam);
    // Forward kinematics of the first trace sample, independently of the log's /tf.
    let s = &t.trace[0];
    assert!(
        (s.joints.t - start.t).abs() < 1e-6,
        "start is the first sample"
    );
    let q = s.wrist_xyzw;
    let base = Pose::from_parts(Vec3::from(s.wrist), Quat::from_xyzw(q[0], q[1], q[2], q[3]));
    let poses = hand.tree.forward_kinematics(&s.joints.q, base);
    let mut seen = vec![0usize; hand.fingers.len()];
    let mut links = vec![0usize; hand.fingers.len()];
    for (li, l) in hand.tree.links.iter().enumerate() {
        let Some(f) = hand.link_finger[li] else {
            continue;
        };
        for c in &l.collisions {
            links[f.0] += 1;
            let (lo, hi) = graspmap::model::object::shape_bounds(c);
            let centre = poses[li].transform_point((lo + hi) / 2.0);
            let (x, y) = cam.project(centre).expect("the camera faces the hand");
            if near(&img, x, y, 2, link_colour(hand, li)) {
                seen[f.0] += 1;
            }
        }
    }
    for (f, finger) in hand.fingers.iter().enumerate() {
        assert!(
            seen[f] >= 1 && seen[f] * 2 >= links[f],
            "finger {}: its colour at {} of its {} links' FK centres",
            finger.name,
            seen[f],
            links[f]
        );
        assert_eq!(link_colour(hand, hand.fingers[f].links[0].0), FINGERS[f]);
    }
    // The object, where its logged pose puts it (the hand is still away from it).
    let o = Vec3::from(t.true_object_pose.xyz);
    let (x, y) = cam.project(o + Vec3::Z * 0.06).unwrap();
    assert!(near(&img, x, y, 1, OBJECT), "object colour at its pose");
    // And nothing of the object's colour where it is not: the top-left corner is background.
    assert_eq!(img.at(0, 0), graspmap::render::raster::BACKGROUND);
}

#[test]
fn force_arrows_end_at_the_logged_contacts_at_the_end_of_closing() {
    let (_, out, _) = trial();
    let t = out.trial.as_ref().unwrap();
    assert!(t.contacts.len() >= 3, "barrett wraps the can");
    let lt = logged();
    let closed = lt.key_frame("closed").unwrap();
    let cam = lt.camera_for(std::slice::from_ref(&closed), 320, 240);
    let img = lt.draw(&closed, &cam);
    let hits = t
        .contacts
        .iter()
        .filter(|c| {
            let (x, y) = cam.project(Vec3::from(c.point)).unwrap();
            near(&img, x, y, 3, FORCE)
        })
        .count();
    assert!(
        hits * 10 >= t.contacts.len() * 9,
        "force arrows at {hits} of {} contacts",
        t.contacts.len()
    );
    // No arrows before the end of closing.
    let start = lt.key_frame("start").unwrap();
    let img0 = lt.draw(&start, &cam);
    let red = (0..img0.height)
        .flat_map(|y| (0..img0.width).map(move |x| (x, y)))
        .filter(|&(x, y)| is_colour(img0.at(x, y), FORCE))
        .count();
    assert_eq!(red, 0, "no force arrows at the start");
}

#[test]
fn key_frames_follow_the_events_and_renders_are_byte_identical() {
    let (_, out, bytes) = trial();
    let t = out.trial.as_ref().unwrap();
    let lt = logged();
    let names: Vec<String> = lt.key_frames().into_iter().map(|k| k.name).collect();
    let e = t.execution.as_ref().unwrap();
    let mut want = vec!["start".to_string()];
    if e.first_touch.is_some() {
        want.push("first_touch".into());
    }
    for i in 0..e.replans.len() {
        want.push(format!("replan{}", i + 1));
    }
    want.push("closed".into());
    want.push("lifted".into());
    assert_eq!(names, want);
    let frames = lt.key_frames();
    let a = graspmap::render::strip(&lt, &frames, 160, 120).png();
    let lt2 = LoggedTrial::from_log(&parse_log(bytes, Path::new("again.mcap")).unwrap()).unwrap();
    let b = graspmap::render::strip(&lt2, &frames, 160, 120).png();
    assert_eq!(a, b, "same log, same PNG bytes");
    // The lifted frame shows the object higher than at the end of closing.
    let cam = lt.camera(160, 120);
    assert_ne!(
        draw(&lt.picture_at(lt.key_frame("lifted").unwrap().t), &cam).data,
        draw(&lt.picture_at(lt.key_frame("closed").unwrap().t), &cam).data
    );
    let lifted = lt.poses_at(lt.key_frame("lifted").unwrap().t)["object"]
        .translation
        .z;
    let closed = lt.poses_at(lt.key_frame("closed").unwrap().t)["object"]
        .translation
        .z;
    assert!(
        lifted - closed > 0.05,
        "held: the object rose {:.3} m",
        lifted - closed
    );
}

const PICTURES_SWEEP: &str = r#"{"version": 1, "name": "pictures", "hands": ["barrett", "karlsruhe"], "scenes": ["large_diameter", "power_sphere"], "rho_m": [0.05], "directions": 1, "seed": 5}"#;

fn small_sweep(test: &str, logs: bool) -> PathBuf {
    let d = setup(test);
    let out = d.join("out");
    run_small_sweep(PICTURES_SWEEP, &out, logs);
    out
}

/// A large sweep's report.html links its trial strips as `strips/*.png` files (so neither the
/// page nor the memory that writes it grows by ~20 KB of inlined PNG per trial); here the
/// threshold is set to 0 to see it on 8 trials: every strip a PNG file, linked, none inlined,
/// and the same pixels as the inlined strips of the self-contained report.
#[test]
fn past_the_inline_limit_the_report_links_strip_files() {
    let out = small_sweep("report_strips", true);
    let inline = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(!out.join("strips").exists(), "8 trials: strips inlined");
    let spec = graspmap::sweep::SweepSpec::parse(PICTURES_SWEEP, Path::new("test.json")).unwrap();
    let mut records: Vec<graspmap::trial::TrialRecord> = std::fs::read_dir(out.join("trials"))
        .unwrap()
        .map(|e| serde_json::from_slice(&std::fs::read(e.unwrap().path()).unwrap()).unwrap())
        .collect();
    records.sort_by_key(|r| r.plan.index);
    graspmap::sweep::outputs::write_report_with(&out, &spec, &records, 0).unwrap();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    // What follows `after` in each strip's <img> tag, up to the closing quote.
    fn strip_srcs<'a>(page: &'a str, after: &str) -> Vec<&'a str> {
        page.split("<img class=\"strip\"")
            .skip(1)
            .map(|t| {
                let t = &t[t.find(after).unwrap() + after.len()..];
                &t[..t.find('"').unwrap()]
            })
            .collect()
    }
    let linked = strip_srcs(&html, "src=\"");
    assert_eq!(linked.len(), records.len());
    let inlined = strip_srcs(&inline, "base64,");
    for ((src, r), b64) in linked.iter().zip(&records).zip(&inlined) {
        let stem = graspmap::trial::TrialRecord::file_stem(&r.plan.id);
        assert_eq!(*src, format!("strips/{stem}.png"), "{}", r.plan.id);
        let png = std::fs::read(out.join(src)).unwrap();
        use base64::Engine;
        let want = base64::engine::general_purpose::STANDARD
            .decode(b64)
            .unwrap();
        assert!(png == want, "{src}: not the inlined strip's bytes");
        assert!(image::load_from_memory(&png).is_ok(), "{src}: not a PNG");
    }
    // Nothing else of the page changed: it shrank by exactly the inlined strips.
    let inlined_bytes: usize = inlined
        .iter()
        .map(|b| "data:image/png;base64,".len() + b.len())
        .sum();
    let linked_bytes: usize = linked.iter().map(|s| s.len()).sum();
    assert_eq!(inline.len() - html.len(), inlined_bytes - linked_bytes);
}

#[test]
fn a_sweep_writes_the_figure_and_a_self_contained_report_html() {
    let out = small_sweep("report_html", true);
    let csv = std::fs::read_to_string(out.join("trials.csv")).unwrap();
    let ids: Vec<String> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().to_string())
        .collect();
    assert_eq!(ids.len(), 8);
    // fig2.png: 2 hands × 2 grasps, every execution cell shows the object and a hand.
    let fig = image::open(out.join("fig2.png")).unwrap().to_rgb8();
    let (cw, ch) = graspmap::render::figure::CELL;
    assert_eq!(fig.width() as usize, 2 * (cw + 4) + 4);
    for hand in 0..2usize {
        for g in 0..2usize {
            let (x0, y0) = (4 + g * (cw + 4), 22 + hand * (16 + 2 * (ch + 4)) + 16);
            let mut object = 0;
            let mut finger = 0;
            for y in y0..y0 + ch {
                for x in x0..x0 + cw {
                    let p = fig.get_pixel(x as u32, y as u32).0;
                    object += usize::from(is_colour(p, OBJECT));
                    finger += usize::from(FINGERS.iter().any(|c| is_colour(p, *c)));
                }
            }
            assert!(
                object > 100 && finger > 100,
                "cell hand {hand} grasp {g}: {object} object px, {finger} finger px"
            );
        }
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("(fig2.png)") && md.contains("(report.html)"));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    // Self-contained: every image inline, nothing fetched.
    assert!(!html.contains("src=\"http") && !html.contains("href=\"http"));
    assert_eq!(html.matches("src=\"data:").count(), ids.len() + 2);
    assert_eq!(html.matches("<img class=\"strip\"").count(), ids.len());
    let table = &html[html.find("<table id=\"trials\"").unwrap()..];
    let table = &table[..table.find("</table>").unwrap()];
    assert_eq!(table.matches("<tr class=").count(), ids.len());
    for id in &ids {
        let stem = id.replace('/', "__");
        assert!(
            html.contains(&format!("graspmap replay logs/{stem}.mcap --verify")),
            "{id}"
        );
        assert!(out.join(format!("logs/{stem}.mcap")).is_file());
    }
    assert_eq!(
        html.matches("<table class=\"contacts\">").count()
            + html
                .matches("No hand–object contact at the end of closing")
                .count(),
        ids.len(),
        "a contact table (or the word that there was none) per trial"
    );
    assert!(html.len() < 1_000_000, "{} bytes for 8 trials", html.len());
    // The same sweep again gives the same report bytes.
    let again = small_sweep("report_html_again", true);
    for f in ["report.html", "fig2.png"] {
        assert!(
            std::fs::read(out.join(f)).unwrap() == std::fs::read(again.join(f)).unwrap(),
            "{f} differs between two runs"
        );
    }
}

#[test]
fn without_logs_the_report_says_so_and_figure_and_render_are_clear_errors() {
    let out = small_sweep("report_nologs", false);
    assert!(!out.join("fig2.png").exists());
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert_eq!(html.matches("No log of this trial").count(), 8);
    assert!(!std::fs::read_to_string(out.join("report.md"))
        .unwrap()
        .contains("fig2.png"));
    let run = |args: &[&str]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_graspmap"))
            .args(args)
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (code, err) = run(&["figure", out.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("logs"), "{err}");
    // figure --out never overwrites a log it reads.
    let with_logs = small_sweep("figure_out", true);
    let victim = std::fs::read_dir(with_logs.join("logs"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| p.to_string_lossy().contains("__none__"))
        .unwrap();
    let before = std::fs::read(&victim).unwrap();
    let (code, err) = run(&[
        "figure",
        with_logs.to_str().unwrap(),
        "--out",
        victim.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert_eq!(
        std::fs::read(&victim).unwrap(),
        before,
        "the log is unchanged"
    );
    // A log with an unknown key frame, a bad size, and drawing over the log itself.
    let (_, _, bytes) = trial();
    let log = out.join("t.mcap");
    std::fs::write(&log, bytes).unwrap();
    let l = log.to_str().unwrap();
    let (code, err) = run(&[
        "render",
        l,
        "--frames",
        "closed,replan9",
        "--out",
        "/tmp/x.png",
    ]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("t.mcap") && err.contains("replan9") && err.contains("start, "),
        "{err}"
    );
    let (code, err) = run(&["render", l, "--size", "10x0", "--out", "/tmp/x.png"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("--size"), "{err}");
    let (code, err) = run(&["render", l, "--view", "30,90", "--out", "/tmp/x.png"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("--view '30,90'"), "{err}");
    let views: Vec<Vec<u8>> = ["10,20", "190,20"]
        .iter()
        .map(|v| {
            let p = out.join(format!("view{}.png", &v[..2]));
            let (code, err) = run(&["render", l, "--view", v, "--out", p.to_str().unwrap()]);
            assert_eq!(code, Some(0), "{err}");
            std::fs::read(p).unwrap()
        })
        .collect();
    assert_ne!(views[0], views[1], "--view moves the camera");
    let (code, err) = run(&["render", l, "--out", l]);
    assert_eq!(code, Some(2), "{err}");
    assert_eq!(std::fs::read(&log).unwrap(), *bytes, "the log is unchanged");
    let png = out.join("t.png");
    let (code, err) = run(&[
        "render",
        l,
        "--frames",
        "all",
        "--comparison",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{err}");
    let img = image::open(&png).unwrap();
    assert_eq!(img.height(), 360);
    let n = logged().key_frames().len() as u32;
    assert_eq!(img.width(), n * 480 + (n - 1) * 2 + 2 + 480);
}

#[test]
fn the_foxglove_layout_names_only_panels_it_configures_and_topics_a_log_has() {
    let text = std::fs::read_to_string(repo().join("docs/foxglove/graspmap-layout.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let configured: Vec<&String> = v["configById"].as_object().unwrap().keys().collect();
    fn leaves<'a>(n: &'a serde_json::Value, out: &mut Vec<&'a str>) {
        match n {
            serde_json::Value::String(s) => out.push(s),
            serde_json::Value::Object(o) => {
                leaves(&o["first"], out);
                leaves(&o["second"], out);
            }
            _ => panic!("layout node {n}"),
        }
    }
    let mut placed = Vec::new();
    leaves(&v["layout"], &mut placed);
    placed.sort();
    let mut want: Vec<&str> = configured.iter().map(|s| s.as_str()).collect();
    want.sort();
    assert_eq!(placed, want, "every configured panel is placed, once");
    // Every topic a panel reads is a channel of a graspmap log.
    let topics: Vec<&str> = graspmap::log::CHANNELS.iter().map(|(t, _)| *t).collect();
    let mut read = Vec::new();
    for (id, c) in v["configById"].as_object().unwrap() {
        if let Some(t) = c.get("topics") {
            read.extend(t.as_object().unwrap().keys().cloned());
        }
        for p in c
            .get("paths")
            .and_then(|p| p.as_array())
            .into_iter()
            .flatten()
        {
            read.push(
                p["value"]
                    .as_str()
                    .unwrap()
                    .split('.')
                    .next()
                    .unwrap()
                    .to_string(),
            );
        }
        if let Some(p) = c.get("topicPath") {
            read.push(p.as_str().unwrap().split('.').next().unwrap().to_string());
        }
        assert!(id.contains('!'), "panel id {id} is Type!name");
    }
    assert!(read.len() >= 5);
    for t in &read {
        assert!(
            topics.contains(&t.as_str()),
            "layout reads {t}, not a log channel"
        );
    }
    // The plotted fields exist in the logged messages.
    let (_, _, bytes) = trial();
    let log = parse_log(bytes, Path::new("l.mcap")).unwrap();
    let first = |topic: &str| -> serde_json::Value {
        let m = log.messages.iter().find(|m| m.topic == topic).unwrap();
        serde_json::from_slice(&m.data).unwrap()
    };
    assert!(first("/joint_states")["position"][0].is_number());
    assert!(first("/tactile/palm")["total_n"].is_number());
    assert!(first("/wrist")["departure_n"].is_number());
    assert!(first("/vf")["comparison"].is_object());
}

#[test]
fn vf_arrows_are_drawn_over_the_grasp_only_when_asked() {
    use graspmap::render::trial::{HUMAN, ROBOT};
    let mut lt = logged();
    let closed = lt.key_frame("closed").unwrap();
    let cam = lt.camera_for(std::slice::from_ref(&closed), 320, 240);
    let count = |img: &RgbImage, c: [f32; 3]| {
        (0..img.height)
            .flat_map(|y| (0..img.width).map(move |x| (x, y)))
            .filter(|&(x, y)| is_colour(img.at(x, y), c))
            .count()
    };
    let plain = lt.draw(&closed, &cam);
    assert_eq!(
        count(&plain, ROBOT) + count(&plain, HUMAN),
        0,
        "no VF arrows by default"
    );
    lt.show_vfs(true);
    let img = lt.draw(&closed, &cam);
    let (robot, human) = lt.vfs_in_world();
    assert!(!robot.is_empty() && !human.is_empty());
    for (vfs, c, who) in [(&robot, ROBOT, "robot"), (&human, HUMAN, "human")] {
        let seen = vfs
            .iter()
            .filter(|(p, n)| {
                let (x, y) = cam.project(*p - *n * 0.02).unwrap();
                near(&img, x, y, 3, c)
            })
            .count();
        assert!(
            seen >= 1,
            "{who}: {seen} of {} VF arrows where the log puts them",
            vfs.len()
        );
    }
}

#[test]
fn a_human_reference_is_drawn_as_its_simulation_ends() {
    // `graspmap reference` makes the reference again (references are not logged): the same
    // world and closing as the reference a sweep scores against, so the same links touch with
    // the same forces, and the picture shows the thumb, the object and the force arrows.
    use graspmap::render::ReferencePicture;
    use graspmap::sim::SimParams;
    let human = load_hand("human");
    let scene = graspmap::model::Scene::load(&repo().join("scenes/large_diameter.json")).unwrap();
    let sim = SimParams::default();
    let r = ReferencePicture::make(&human, &scene, &sim).unwrap();
    let t = graspmap::execute::run_human_reference(&human, &scene, &sim).unwrap();
    let loaded = |cs: &[graspmap::sim::contacts::HandContact]| {
        let mut v: Vec<(String, u32)> = cs
            .iter()
            .filter(|c| c.force_n > 0.0)
            .map(|c| (c.link.clone(), c.force_n.to_bits()))
            .collect();
        v.sort();
        v
    };
    assert!(!loaded(&r.contacts).is_empty());
    assert_eq!(loaded(&r.contacts), loaded(&t.contacts));
    let views = [graspmap::render::trial::view_from(270.0, 0.0), r.view];
    let img = r.strip(&views, 160, 120);
    assert_eq!((img.width, img.height), (2 * 160 + 2, 120));
    let count = |c: [f32; 3]| {
        (0..img.height)
            .flat_map(|y| (0..img.width).map(move |x| (x, y)))
            .filter(|&(x, y)| is_colour(img.at(x, y), c))
            .count()
    };
    let thumb = human
        .fingers
        .iter()
        .position(|f| f.name == "thumb")
        .unwrap();
    for (what, c) in [
        ("thumb", FINGERS[thumb]),
        ("object", OBJECT),
        ("force arrows", FORCE),
    ] {
        assert!(count(c) > 20, "{what}: {} pixels", count(c));
    }
    let again = ReferencePicture::make(&human, &scene, &sim).unwrap();
    assert_eq!(again.strip(&views, 160, 120).png(), img.png());
}
