//! The loaded set of models every command works on: robot hands, the human hand (the
//! reference every robot grasp is scored against) and scenes, each compiled once and shared
//! read-only by every trial. Also what a log needs to be self-contained: the input files in the
//! order they were read, for the configuration fingerprint and the log attachments.

use super::{HandModel, Scene};
use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Name of the human hand's folder under the hands folder.
pub const HUMAN: &str = "human";

/// Hands, the human hand and scenes, immutable once loaded (`Send + Sync`).
#[derive(Debug)]
pub struct Models {
    /// Robot hands by the name they were asked for (a folder name under the hands folder, or a
    /// path to a hand folder).
    pub hands: BTreeMap<String, HandModel>,
    /// The human hand (`hands/human/`).
    pub human: HandModel,
    /// Scenes by name (file stem).
    pub scenes: BTreeMap<String, Scene>,
    /// Every input file read, in reading order: (path, bytes). The fingerprint hashes them.
    inputs: Vec<(PathBuf, Vec<u8>)>,
}

/// The files of a hand folder, sorted (what a hand is made of).
fn mesh_files(tree: &crate::model::KinematicTree) -> Vec<PathBuf> {
    tree.meshes().iter().map(|m| m.file.clone()).collect()
}

fn dir_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

impl Models {
    /// Loads `hands` (names under `hands_dir` or folder paths), the human hand from
    /// `hands_dir/human` and `scenes` (stems under `scenes_dir`).
    pub fn load(
        hands_dir: &Path,
        scenes_dir: &Path,
        hands: &[String],
        scenes: &[String],
    ) -> Result<Models> {
        let mut m = Models::with_human(hands_dir, hands)?;
        for s in scenes {
            m.add_scene(&Models::scene_path(scenes_dir, s)?)?;
        }
        Ok(m)
    }

    /// Loads `hands` and the human hand, with no scenes yet (add them with [`Models::add_scene`]).
    pub fn with_human(hands_dir: &Path, hands: &[String]) -> Result<Models> {
        let dirs = hands
            .iter()
            .map(|h| Ok((h.clone(), super::hand::resolve_hand_dir(hands_dir, h)?)))
            .collect::<Result<Vec<_>>>()?;
        Models::from_dirs(&dirs, &hands_dir.join(HUMAN))
    }

    /// One hand given by name or folder (as on a command line) and the human hand. Returns the
    /// models and the hand's name (its `hand.json` name); when that hand is the human hand
    /// itself, it is not also a robot hand.
    pub fn with_hand(hands_dir: &Path, hand: &str) -> Result<(Models, String)> {
        let dir = super::hand::resolve_hand_dir(hands_dir, hand)?;
        let mut m = Models::from_dirs(&[(hand.to_string(), dir)], &hands_dir.join(HUMAN))?;
        let h = m.hands.remove(hand).expect("the hand was just loaded");
        let name = h.name.clone();
        if name != HUMAN {
            m.hands.insert(name.clone(), h);
        }
        Ok((m, name))
    }

    /// Loads robot hands from their folders (name, folder) and the human hand from `human_dir`.
    pub fn from_dirs(hands: &[(String, PathBuf)], human_dir: &Path) -> Result<Models> {
        let mut inputs = Vec::new();
        let mut loaded = BTreeMap::new();
        for (h, dir) in hands {
            read_inputs(&dir_files(dir), &mut inputs);
            let hand = HandModel::load(dir)?;
            read_inputs(&mesh_files(&hand.tree), &mut inputs);
            loaded.insert(h.clone(), hand);
        }
        read_inputs(&dir_files(human_dir), &mut inputs);
        let human = HandModel::load(human_dir)?;
        Ok(Models {
            hands: loaded,
            human,
            scenes: BTreeMap::new(),
            inputs,
        })
    }

    /// The file of scene `name` under `scenes_dir`; an unknown scene is an error naming it.
    pub fn scene_path(scenes_dir: &Path, name: &str) -> Result<PathBuf> {
        let p = scenes_dir.join(format!("{name}.json"));
        if p.is_file() {
            Ok(p)
        } else {
            Err(Error::Usage(format!(
                "unknown scene '{name}': {} not found",
                p.display()
            )))
        }
    }

    /// Loads a scene file (and records it, its object and fixtures as inputs); returns its name.
    pub fn add_scene(&mut self, path: &Path) -> Result<String> {
        let sc = Scene::load(path)?;
        let mut files = vec![path.to_path_buf()];
        for o in std::iter::once(&sc.object).chain(sc.fixtures.iter().map(|(f, _)| f)) {
            files.push(o.path.clone());
            files.push(o.path.with_extension("json"));
            files.extend(mesh_files(&o.tree));
        }
        read_inputs(&files, &mut self.inputs);
        let name = sc.name.clone();
        self.scenes.insert(name.clone(), sc);
        Ok(name)
    }

    /// Adds an already built scene (e.g. one whose grasp came from the vision stage).
    pub fn insert_scene(&mut self, scene: Scene) {
        self.scenes.insert(scene.name.clone(), scene);
    }

    /// A robot hand by the name it was loaded under.
    pub fn hand(&self, name: &str) -> Result<&HandModel> {
        self.hands.get(name).ok_or_else(|| {
            Error::Usage(format!(
                "hand '{name}' is not loaded (loaded: {})",
                self.hands.keys().cloned().collect::<Vec<_>>().join(", ")
            ))
        })
    }

    /// A scene by name.
    pub fn scene(&self, name: &str) -> Result<&Scene> {
        self.scenes.get(name).ok_or_else(|| {
            Error::Usage(format!(
                "scene '{name}' is not loaded (loaded: {})",
                self.scenes.keys().cloned().collect::<Vec<_>>().join(", ")
            ))
        })
    }

    /// Every input file read so far, in reading order (outputs must not go among them).
    pub fn input_files(&self) -> impl Iterator<Item = &Path> {
        self.inputs.iter().map(|(p, _)| p.as_path())
    }

    /// Configuration fingerprint (16 hex digits): FNV-1a over `prefix` (e.g. the sweep spec and
    /// the graspmap version) and every input file's name and bytes. File names, not folders,
    /// are hashed, so the fingerprint does not depend on where the repository is checked out.
    pub fn fingerprint(&self, prefix: &[(&str, &[u8])]) -> String {
        let mut parts: Vec<&[u8]> = Vec::new();
        for (name, bytes) in prefix {
            parts.push(name.as_bytes());
            parts.push(bytes);
        }
        let names: Vec<String> = self
            .inputs
            .iter()
            .map(|(p, _)| {
                p.file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default()
            })
            .collect();
        for ((_, b), n) in self.inputs.iter().zip(&names) {
            parts.push(n.as_bytes());
            parts.push(b);
        }
        format!("{:016x}", crate::math::fnv1a(&parts))
    }

    /// The input files a trial of `hand` on `scene` depends on — the hand's and the human
    /// hand's URDF and JSON files, the scene file, its object and fixture URDFs and their
    /// property files — each with the name it has in a trial log (a log attaches exactly these
    /// so it can be replayed alone): its role in the repository layout (`hands/<hand folder>/…`, `objects/…`, `scenes/…`), wherever the file lives, so
    /// a replay rebuilds that layout (a what-if hand from a user's folder included). Sorted by
    /// name.
    pub fn trial_attachments(&self, hand: &HandModel, scene: &Scene) -> Vec<(String, PathBuf)> {
        let file = |p: &Path| {
            p.file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default()
        };
        let mut files: Vec<(String, PathBuf)> = Vec::new();
        for h in [hand, &self.human] {
            let folder = format!("hands/{}", file(&h.dir));
            for f in ["hand.json", "preshapes.json", "mapping.json"] {
                files.push((format!("{folder}/{f}"), h.dir.join(f)));
            }
            files.push((
                format!("{folder}/{}", file(&h.tree.path)),
                h.tree.path.clone(),
            ));
            // Meshes where the URDF finds them again after extraction (mesh::attach_name).
            for m in h.tree.meshes() {
                files.push((format!("{folder}/{}", m.attach_as), m.file.clone()));
            }
        }
        files.push((format!("scenes/{}", file(&scene.path)), scene.path.clone()));
        for o in std::iter::once(&scene.object).chain(scene.fixtures.iter().map(|(f, _)| f)) {
            files.push((format!("objects/{}", file(&o.path)), o.path.clone()));
            for m in o.tree.meshes() {
                files.push((format!("objects/{}", m.attach_as), m.file.clone()));
            }
            let side = o.path.with_extension("json");
            if side.is_file() {
                files.push((format!("objects/{}", file(&side)), side));
            }
        }
        files.sort();
        files.dedup();
        files
    }
}

/// Reads the files that exist into `inputs` (a missing optional sidecar is skipped; the loaders
/// report missing required files with their own errors).
fn read_inputs(files: &[PathBuf], inputs: &mut Vec<(PathBuf, Vec<u8>)>) {
    for f in files {
        if let Ok(b) = std::fs::read(f) {
            inputs.push((f.clone(), b));
        }
    }
}
