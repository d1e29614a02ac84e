//! Collision meshes of URDFs as people write them: STL (binary and ASCII) and Wavefront OBJ,
//! with `scale`, found by relative path, `file://` or `package://NAME/...`, each used as its
//! convex hull (parry). A model folder that travels (a trial log's attachments) keeps every
//! mesh at a name derived from the URDF's text alone ([`attach_name`]), and lookup falls back to
//! that name, so an extracted log resolves its meshes without the user's packages.

use crate::math::Vec3;
use std::path::{Component, Path, PathBuf};

/// A collision mesh, used as its convex hull.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    /// The file read.
    pub file: PathBuf,
    /// Where a log keeps it, relative to the URDF's folder ([`attach_name`]).
    pub attach_as: String,
    /// Vertices read (after `scale`), m.
    pub vertices: usize,
    /// Hull vertices in the shape frame (after `scale`), m.
    pub points: Vec<Vec3>,
    /// Hull triangles (indices into `points`, counter-clockwise seen from outside).
    pub triangles: Vec<[u32; 3]>,
    /// Convex parts (points, triangles) of a convex decomposition, when the model asked for one
    /// (`"mesh_collision": "decomposition"` in hand.json); empty = the hull is the shape.
    pub parts: Vec<(Vec<Vec3>, Vec<[u32; 3]>)>,
}

/// The package roots searched for `package://NAME/...`: the URDF folder's `packages/`, then
/// `ROS_PACKAGE_PATH` (`--package-path DIR` puts DIR first on it). A root may be a package's
/// parent (ROOT/NAME/...) or the package itself (a folder called NAME).
pub fn package_roots(urdf_dir: &Path) -> Vec<PathBuf> {
    let mut roots = vec![urdf_dir.join("packages")];
    if let Some(p) = std::env::var_os("ROS_PACKAGE_PATH") {
        roots.extend(std::env::split_paths(&p).filter(|p| !p.as_os_str().is_empty()));
    }
    roots
}

/// Where a log keeps a mesh the URDF names `filename`, relative to the URDF's folder:
/// `package://NAME/REST` → `packages/NAME/REST`; a relative path inside the folder → itself;
/// anything else (absolute, `file://`, `..`) → `external/...` with `..` written as `up`.
pub fn attach_name(filename: &str) -> String {
    if let Some(rest) = filename.strip_prefix("package://") {
        return format!("packages/{}", sanitize(rest));
    }
    let f = filename.strip_prefix("file://").unwrap_or(filename);
    let p = Path::new(f);
    let inside = p
        .components()
        .all(|c| matches!(c, Component::Normal(_) | Component::CurDir));
    if inside {
        sanitize(f)
    } else {
        format!("external/{}", sanitize(f))
    }
}

fn sanitize(p: &str) -> String {
    Path::new(p)
        .components()
        .filter_map(|c| match c {
            Component::Normal(s) => Some(s.to_string_lossy().into_owned()),
            Component::ParentDir => Some("up".into()),
            _ => None,
        })
        .collect::<Vec<_>>()
        .join("/")
}

/// Resolves a URDF mesh `filename` against the URDF in `urdf_dir`. Err: the places tried.
pub fn resolve(filename: &str, urdf_dir: &Path) -> Result<PathBuf, String> {
    let mut tried = Vec::new();
    if let Some(rest) = filename.strip_prefix("package://") {
        let (name, sub) = rest.split_once('/').unwrap_or((rest, ""));
        for root in package_roots(urdf_dir) {
            // ROOT/NAME/SUB, or ROOT/SUB when ROOT is the package NAME itself.
            let mut cands = vec![root.join(name).join(sub)];
            if root.file_name().is_some_and(|n| n == name) {
                cands.push(root.join(sub));
            }
            if let Some(c) = cands.into_iter().find(|c| c.is_file()) {
                return Ok(c);
            }
            tried.push(root.join(name).join(sub).display().to_string());
        }
    } else {
        let f = filename.strip_prefix("file://").unwrap_or(filename);
        let c = urdf_dir.join(f);
        if c.is_file() {
            return Ok(c);
        }
        tried.push(c.display().to_string());
    }
    let kept = urdf_dir.join(attach_name(filename));
    if kept.is_file() {
        return Ok(kept);
    }
    if filename.starts_with("package://") && std::env::var_os("ROS_PACKAGE_PATH").is_none() {
        tried.push("(ROS_PACKAGE_PATH is not set; --package-path DIR adds a package root)".into());
    }
    Err(tried.join(", "))
}

/// Reads the vertices and triangles of an STL or OBJ file (by extension). Err: what is wrong.
pub fn read_mesh(file: &Path) -> Result<(Vec<Vec3>, Vec<[u32; 3]>), String> {
    let ext = file
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "stl" => {
            let mut f = std::fs::File::open(file).map_err(|e| e.to_string())?;
            let m = stl_io::read_stl(&mut f).map_err(|e| format!("not a readable STL file: {e}"))?;
            let v = m
                .vertices
                .iter()
                .map(|v| Vec3::new(v[0], v[1], v[2]))
                .collect();
            let t = m
                .faces
                .iter()
                .map(|f| f.vertices.map(|i| i as u32))
                .collect();
            Ok((v, t))
        }
        "obj" => {
            let opts = tobj::LoadOptions {
                single_index: true,
                triangulate: true,
                ..Default::default()
            };
            let (models, _) = tobj::load_obj(file, &opts)
                .map_err(|e| format!("not a readable OBJ file: {e}"))?;
            let (mut v, mut t) = (Vec::new(), Vec::new());
            for m in &models {
                let base = v.len() as u32;
                v.extend(
                    m.mesh
                        .positions
                        .chunks_exact(3)
                        .map(|p| Vec3::new(p[0], p[1], p[2])),
                );
                t.extend(
                    m.mesh
                        .indices
                        .chunks_exact(3)
                        .map(|c| [base + c[0], base + c[1], base + c[2]]),
                );
            }
            Ok((v, t))
        }
        "dae" => Err("COLLADA (.dae) meshes are not read; convert the collision mesh to STL or OBJ (e.g. with meshlab or trimesh)".into()),
        _ => Err(format!("unknown mesh format '.{ext}' (STL and OBJ are read)")),
    }
}

/// Loads a mesh and its convex hull (and, with `decompose`, its convex decomposition by
/// V-HACD, parry's default parameters). `scale` is URDF's per-axis scale. Err: the reason.
pub fn load(
    filename: &str,
    urdf_dir: &Path,
    scale: [f64; 3],
    decompose: bool,
) -> Result<Mesh, String> {
    let file = resolve(filename, urdf_dir)
        .map_err(|t| format!("mesh '{filename}' not found (looked in {t})"))?;
    let what = |r: String| format!("mesh '{filename}' ({}): {r}", file.display());
    if !scale
        .iter()
        .all(|s| s.is_finite() && *s != 0.0 && s.abs() <= 1e6)
    {
        return Err(what(format!("scale {scale:?} must be finite and non-zero")));
    }
    let s = Vec3::new(scale[0] as f32, scale[1] as f32, scale[2] as f32);
    let (verts, tris) = read_mesh(&file).map_err(what)?;
    let verts: Vec<Vec3> = verts.into_iter().map(|v| v * s).collect();
    if verts.len() < 4 {
        return Err(what(format!(
            "{} vertices: a solid needs at least 4",
            verts.len()
        )));
    }
    if let Some(v) = verts
        .iter()
        .find(|v| !v.is_finite() || v.abs().max_element() > 1e3)
    {
        return Err(what(format!(
            "vertex {v:?} is not finite or beyond ±1000 m"
        )));
    }
    let (lo, hi) = verts.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), v| (lo.min(*v), hi.max(*v)),
    );
    let extent = (hi - lo).max_element();
    if extent > 10.0 {
        return Err(what(format!("{extent:.1} m across: a hand or object part is not that big; millimetre units need scale=\"0.001 0.001 0.001\"")));
    }
    if (hi - lo).min_element() < 1e-6 {
        return Err(what(
            "flat: all vertices lie in a plane, so it has no volume".into(),
        ));
    }
    let (points, triangles) = rapier3d::parry::transformation::convex_hull(&verts);
    if triangles.len() < 4 {
        return Err(what("its convex hull is degenerate (no volume)".into()));
    }
    let parts = if decompose {
        if tris
            .iter()
            .any(|t| t.iter().any(|&i| i as usize >= verts.len()))
        {
            return Err(what(
                "a triangle refers to a vertex the file does not have".into(),
            ));
        }
        let vh = rapier3d::parry::transformation::vhacd::VHACD::decompose(
            &Default::default(),
            &verts,
            &tris,
            true,
        );
        vh.compute_exact_convex_hulls(&verts, &tris)
            .into_iter()
            .filter(|(p, t)| p.len() >= 4 && t.len() >= 4)
            .collect::<Vec<_>>()
    } else {
        Vec::new()
    };
    if decompose && parts.is_empty() {
        return Err(what(
            "its convex decomposition has no part with volume".into(),
        ));
    }
    Ok(Mesh {
        file,
        attach_as: attach_name(filename),
        vertices: verts.len(),
        points,
        triangles,
        parts,
    })
}

/// Writes a closed triangle mesh as binary STL (for tools and tests).
pub fn write_stl(path: &Path, vertices: &[Vec3], triangles: &[[u32; 3]]) -> std::io::Result<()> {
    let tris: Vec<stl_io::Triangle> = triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            let n = (b - a).cross(c - a).normalize_or_zero();
            stl_io::Triangle {
                normal: stl_io::Normal::new([n.x, n.y, n.z]),
                vertices: [a, b, c].map(|v| stl_io::Vertex::new([v.x, v.y, v.z])),
            }
        })
        .collect();
    let mut f = std::fs::File::create(path)?;
    stl_io::write_stl(&mut f, tris.iter())
}
