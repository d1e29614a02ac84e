//! Commands about the models themselves: `validate`, `list`, `vf`.

use crate::error::{Error, Result};
use crate::model::report::HandReport;
use crate::model::{HandModel, ObjectModel, Scene};
use std::path::{Path, PathBuf};

/// What a validated file turned out to be.
#[derive(Debug)]
pub enum Validated {
    /// A hand folder.
    Hand(Box<HandModel>),
    /// An object URDF.
    Object(Box<ObjectModel>),
    /// A scene file.
    Scene(Box<Scene>),
}

/// Validates one path: a hand folder (or a file inside one), an object URDF or a scene JSON.
pub fn validate_path(path: &Path) -> Result<Validated> {
    if path.is_dir() {
        return Ok(Validated::Hand(Box::new(HandModel::load(path)?)));
    }
    if !path.exists() {
        return Err(Error::Io {
            path: path.to_path_buf(),
            err: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        });
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    if dir.join("hand.json").is_file() {
        return Ok(Validated::Hand(Box::new(HandModel::load(dir)?)));
    }
    match path.extension().and_then(|e| e.to_str()) {
        Some("urdf") => Ok(Validated::Object(Box::new(ObjectModel::load(path)?))),
        Some("json") => Ok(Validated::Scene(Box::new(Scene::load(path)?))),
        _ => Err(Error::Usage(format!("{}: don't know how to validate this file (expected a hand folder, .urdf or scene .json)", path.display()))),
    }
}

fn describe(v: &Validated) -> String {
    match v {
        Validated::Hand(h) => {
            let mut s = HandReport::new(h).to_string();
            s.push_str(&review_notes(&h.dir));
            s
        }
        Validated::Object(o) => {
            let (lo, hi) = o.bounds();
            let s = (hi - lo) * 1e3;
            format!(
                "object '{}' ({}): {} shapes, mass {:.3} kg, bounds {:.1} x {:.1} x {:.1} mm, friction {}\n  {}\n",
                o.name,
                o.path.display(),
                o.shapes.len(),
                o.mass,
                s.x,
                s.y,
                s.z,
                o.props.friction,
                o.props.description
            )
        }
        Validated::Scene(s) => {
            let n = s.human_palm_normal_world();
            let horizontal = n.z.abs() < std::f32::consts::FRAC_1_SQRT_2;
            format!(
                "scene '{}' ({}): grasp {}; object '{}' at [{:.3}, {:.3}, {:.3}] m; {} fixtures; human palm normal [{:.2}, {:.2}, {:.2}] -> {} approach\n",
                s.name,
                s.path.display(),
                s.grasp,
                s.object.name,
                s.world_t_object.translation.x,
                s.world_t_object.translation.y,
                s.world_t_object.translation.z,
                s.fixtures.len(),
                n.x,
                n.y,
                n.z,
                if horizontal { "side" } else { "top" }
            )
        }
    }
}

fn json_of(v: &Validated) -> serde_json::Value {
    match v {
        Validated::Hand(h) => serde_json::to_value(HandReport::new(h)).unwrap_or_default(),
        Validated::Object(o) => {
            serde_json::json!({ "object": o.name, "mass_kg": o.mass, "shapes": o.shapes.len(), "props": o.props })
        }
        Validated::Scene(s) => {
            serde_json::json!({ "scene": s.name, "grasp": s.grasp.id(), "object": s.object.name })
        }
    }
}

pub(super) fn files_in(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.extension().and_then(|e| e.to_str()) == Some(ext))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

pub(super) fn hand_dirs(hands_dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(hands_dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.join("hand.json").is_file())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// `validate FILE...`: exit 2 if any file failed.
pub(super) fn validate(hands_dir: &Path, files: &[PathBuf], json: bool) -> Result<i32> {
    let mut failed = 0;
    for f in files {
        match validate_path(f) {
            Ok(v) => {
                if json {
                    println!("{}", json_of(&v));
                } else {
                    print!("{}", describe(&v));
                }
                if let Validated::Scene(_) = v {
                    failed += check_start_poses(hands_dir, f, json);
                }
            }
            Err(e) => {
                eprintln!("error: {e}");
                failed += 1;
            }
        }
    }
    Ok(if failed > 0 { 2 } else { 0 })
}

/// A scene starts at rest for every robot hand under `hands_dir`: each hand's start pose
/// (approach start, open preshape) must be clear of the object and the fixtures. Returns the
/// number of hands that start inside something (each reported as an error).
fn check_start_poses(hands_dir: &Path, scene: &Path, quiet: bool) -> usize {
    use crate::model::models::HUMAN;
    let human = hands_dir.join(HUMAN);
    if !human.join("hand.json").is_file() {
        return 0;
    }
    let mut bad = 0;
    for d in hand_dirs(hands_dir).iter().filter(|d| !d.ends_with(HUMAN)) {
        let name = d
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        let depth = crate::model::Models::from_dirs(&[(name.clone(), d.clone())], &human).and_then(
            |mut m| {
                let sc = m.add_scene(scene)?;
                let spec = crate::execute::TrialSpec::single(
                    &name,
                    &sc,
                    crate::execute::ObjectError::NONE,
                    0,
                    false,
                );
                crate::trial::start_penetration(&m, &spec, &crate::trial::Params::default())
            },
        );
        let who = StartPose {
            label: format!("hand '{name}'"),
            name: name.clone(),
            pose: "its start pose",
            remedy: "the approach would start in collision",
        };
        bad += who.report(scene, depth, quiet);
    }
    // The human reference is built where the scene puts the palm, in its open preshape: it
    // must start clear too, or its object is already squeezed before the fingers close.
    let depth = crate::model::Models::from_dirs(&[], &human).and_then(|mut m| {
        let sc = m.add_scene(scene)?;
        crate::trial::human_start_penetration(&m, &sc, &crate::trial::Params::default())
    });
    let who = StartPose {
        label: "the human reference".into(),
        name: "the human reference".into(),
        pose: "its start pose (human_palm_in_object, the open preshape)",
        remedy: "move the palm or open the preshape",
    };
    bad += who.report(scene, depth, quiet);
    bad
}

/// Who a start-pose check was for, and how to word its verdict.
struct StartPose {
    /// In error messages: "hand 'barrett'".
    label: String,
    /// In the "clear" line: "barrett".
    name: String,
    pose: &'static str,
    remedy: &'static str,
}

impl StartPose {
    /// Prints the verdict on a start pose `depth` m deep; returns 1 when it is an error.
    fn report(&self, scene: &Path, depth: Result<f32>, quiet: bool) -> usize {
        let tol = crate::model::scene::START_PENETRATION_TOL_M;
        match depth {
            Ok(dp) if dp > tol => {
                eprintln!(
                    "error: {}: {}: {} puts the hand {:.1} mm inside the object or a fixture (at most {:.1} mm): {}",
                    scene.display(),
                    self.label,
                    self.pose,
                    dp * 1e3,
                    tol * 1e3,
                    self.remedy
                );
                1
            }
            Ok(dp) => {
                if !quiet {
                    println!("  start pose of {}: clear ({:.1} mm)", self.name, dp * 1e3);
                }
                0
            }
            Err(e) => {
                eprintln!("error: {}: {}: {e}", scene.display(), self.label);
                1
            }
        }
    }
}

/// Validates every hand folder, object URDF and scene of the given folders; returns how many
/// files there were and how many failed.
pub(super) fn validate_all(
    hands_dir: &Path,
    objects_dir: &Path,
    scenes_dir: &Path,
) -> Result<(usize, usize)> {
    let mut paths: Vec<PathBuf> = hand_dirs(hands_dir);
    paths.extend(files_in(objects_dir, "urdf"));
    paths.extend(files_in(scenes_dir, "json"));
    if paths.is_empty() {
        return Err(Error::Usage(format!(
            "nothing to validate in {}, {}, {}",
            hands_dir.display(),
            objects_dir.display(),
            scenes_dir.display()
        )));
    }
    let mut failed = 0;
    for p in &paths {
        match validate_path(p) {
            Ok(v) => {
                print!("{}", describe(&v));
                if let Validated::Scene(_) = v {
                    failed += check_start_poses(hands_dir, p, false);
                }
            }
            Err(e) => {
                eprintln!("error: {e}");
                failed += 1;
            }
        }
    }
    Ok((paths.len(), failed))
}

/// `list`: hands with their preshapes, scenes with their grasps.
pub(super) fn list(hands_dir: &Path, scenes_dir: &Path) -> Result<i32> {
    for d in hand_dirs(hands_dir) {
        match HandModel::load(&d) {
            Ok(h) => println!(
                "hand {:<10} preshapes: {}",
                h.name,
                h.preshapes.keys().cloned().collect::<Vec<_>>().join(", ")
            ),
            Err(e) => println!("hand {} (error: {e})", d.display()),
        }
    }
    for s in files_in(scenes_dir, "json") {
        match Scene::load(&s) {
            Ok(sc) => println!("scene {:<15} grasp {}", sc.name, sc.grasp),
            Err(e) => println!("scene {} (error: {e})", s.display()),
        }
    }
    Ok(0)
}

fn load_contact_set(p: &Path) -> Result<crate::vf::VfDecomposition> {
    let set: crate::vf::ContactSet = crate::error::read_json(p)?;
    if set.version != 1 {
        return Err(Error::invalid(
            p,
            "version",
            format!(
                "unsupported version {} (this graspmap reads version 1)",
                set.version
            ),
        ));
    }
    crate::vf::decompose(&set).map_err(|e| Error::invalid(p, "fingers", e.to_string()))
}

/// `vf CONTACTS [--against HUMAN]`.
pub(super) fn vf(contacts: &Path, against: Option<&Path>, json: bool) -> Result<i32> {
    let robot = load_contact_set(contacts)?;
    let cmp = match against {
        Some(h) => {
            let human = load_contact_set(h)?;
            let c = crate::vf::compare(&robot, &human);
            Some((human, c))
        }
        None => None,
    };
    if json {
        let v = match &cmp {
            Some((h, c)) => {
                serde_json::json!({ "decomposition": robot, "against": h, "comparison": c })
            }
            None => serde_json::json!({ "decomposition": robot }),
        };
        println!("{}", crate::error::to_json_pretty(&v, "the VF result")?);
    } else {
        print!("{}: {robot}", contacts.display());
        if let (Some((h, c)), Some(a)) = (&cmp, against) {
            print!("{}: {h}{c}", a.display());
        }
    }
    Ok(0)
}

/// `hand init URDF --out DIR`.
pub(super) fn hand_init(urdf: &Path, out: &Path) -> Result<i32> {
    if out.exists()
        && std::fs::read_dir(out)
            .map_err(|e| crate::error::io_err(out, e))?
            .next()
            .is_some()
    {
        return Err(Error::Usage(format!(
            "{}: exists and is not empty; hand init writes a new hand folder (choose another --out)",
            out.display()
        )));
    }
    let s = crate::model::init::scaffold(urdf)?;
    std::fs::create_dir_all(out).map_err(|e| crate::error::io_err(out, e))?;
    let pretty = |v: &serde_json::Value, what: &str| crate::error::to_json_pretty(v, what);
    let review = serde_json::json!({ "version": 1, "source": urdf.display().to_string(), "unreviewed": s.review });
    for (name, text) in [
        (s.urdf_file.clone(), s.urdf.clone()),
        ("hand.json".to_string(), pretty(&s.hand_json, "hand.json")?),
        (
            "preshapes.json".to_string(),
            pretty(&s.preshapes_json, "preshapes.json")?,
        ),
        (
            "mapping.json".to_string(),
            pretty(&s.mapping_json, "mapping.json")?,
        ),
        ("review.json".to_string(), pretty(&review, "review.json")?),
    ] {
        crate::error::write_atomic(&out.join(&name), text.as_bytes())?;
    }
    // The scaffold must load as a hand; if it does not, say what to fix (the files stay).
    crate::model::HandModel::load(out)?;
    println!(
        "wrote {} ({}, hand.json, preshapes.json, mapping.json, review.json): palm link '{}', fingers {}, {} closing and {} abduction joints",
        out.display(),
        s.urdf_file,
        s.palm_link,
        s.fingers[1..].join(", "),
        s.closing.len(),
        s.abduction.len()
    );
    println!("inferred (review each, then delete review.json):");
    for r in &s.review {
        println!("  - {r}");
    }
    println!("next: graspmap validate {} ; graspmap close --hand {} --preshape power --object objects/large_cylinder.urdf", out.display(), out.display());
    Ok(0)
}

/// What a scaffolded hand folder still needs a human to decide (its `review.json`, written by
/// `hand init`; deleting it marks the hand reviewed).
fn review_notes(dir: &Path) -> String {
    let f = dir.join("review.json");
    let Ok(text) = std::fs::read_to_string(&f) else {
        return String::new();
    };
    let items: Vec<String> = serde_json::from_str::<serde_json::Value>(&text)
        .ok()
        .and_then(|v| v["unreviewed"].as_array().cloned())
        .unwrap_or_default()
        .iter()
        .filter_map(|x| x.as_str().map(String::from))
        .collect();
    let mut s = format!(
        "  NEEDS REVIEW ({}; delete it when every item is checked): {} inferred decisions\n",
        f.display(),
        items.len()
    );
    for i in items {
        s.push_str(&format!("    - {i}\n"));
    }
    s
}
