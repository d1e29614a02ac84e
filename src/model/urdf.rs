//! URDF → [`KinematicTree`]: the compile step. All semantic checks live here (tree shape,
//! limits, masses, finiteness, mimic targets, geometry) and every error names the file and the
//! element, e.g. `hands/barrett/barrett.urdf: joint 'f1_j2': lower 1.2 > upper 0.4`.
//!
//! Only standard URDF is accepted: box, cylinder, sphere and mesh (STL/OBJ collision meshes,
//! used as their convex hulls: `mesh`). urdf-rs also parses a nonstandard `<capsule>`; we refuse
//! it so our models load in ROS, MuJoCo and PyBullet too.

use crate::error::{Error, Result};
use crate::math::{pose_from_xyz_rpy, Pose, Vec3};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Index of a link in [`KinematicTree::links`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct LinkId(pub usize);

/// Index of a joint in [`KinematicTree::joints`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct JointId(pub usize);

/// A primitive collision or visual shape in its link's frame. URDF conventions: box by full
/// size, cylinder along its local z.
#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    /// Full edge lengths, m.
    Box {
        /// (x, y, z) edge lengths, m.
        size: Vec3,
    },
    /// Cylinder along local z, m.
    Cylinder {
        /// Radius, m.
        radius: f32,
        /// Length along z, m.
        length: f32,
    },
    /// Sphere, m.
    Sphere {
        /// Radius, m.
        radius: f32,
    },
    /// A mesh (STL or OBJ), simulated and drawn as its convex hull.
    Mesh {
        /// The mesh and its hull (shared: models are cloned per hand, never the mesh).
        mesh: std::sync::Arc<super::mesh::Mesh>,
    },
}

/// One `<collision>` element.
#[derive(Clone, Debug)]
pub struct Shape {
    /// Pose of the shape in the link frame.
    pub origin: Pose,
    /// The primitive.
    pub geometry: Geometry,
}

/// `<inertial>`: mass (kg), centre of mass in the link frame (m), inertia about the COM (kg·m²,
/// expressed in the inertial origin's frame, [ixx, iyy, izz, ixy, ixz, iyz]).
#[derive(Clone, Debug)]
pub struct Inertial {
    /// Mass, kg.
    pub mass: f32,
    /// Inertial frame in the link frame.
    pub origin: Pose,
    /// [ixx, iyy, izz, ixy, ixz, iyz], kg·m².
    pub inertia: [f32; 6],
}

/// One `<link>`.
#[derive(Clone, Debug)]
pub struct Link {
    /// Link name.
    pub name: String,
    /// `None` when the URDF gives no inertial (allowed only for links on fixed joints).
    pub inertial: Option<Inertial>,
    /// Collision shapes.
    pub collisions: Vec<Shape>,
}

/// Joint type (the subset the harness simulates).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    /// Hinge about `axis`, limited.
    Revolute,
    /// Slider along `axis`, limited.
    Prismatic,
    /// Rigid attachment.
    Fixed,
}

/// `<limit>`: position range (rad or m), effort (N·m or N) and velocity (rad/s or m/s).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Limit {
    /// Lower position bound.
    pub lower: f32,
    /// Upper position bound.
    pub upper: f32,
    /// Maximum effort: used as the actuator's stall torque.
    pub effort: f32,
    /// Maximum speed: used as the actuator's closing speed unless a preshape says otherwise.
    pub velocity: f32,
}

/// `<mimic>`: q = multiplier · q_leader + offset.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Mimic {
    /// The joint followed.
    pub leader: JointId,
    /// Coupling ratio.
    pub multiplier: f32,
    /// Offset, rad or m.
    pub offset: f32,
}

/// One `<joint>`.
#[derive(Clone, Debug)]
pub struct Joint {
    /// Joint name.
    pub name: String,
    /// Type.
    pub kind: JointKind,
    /// Parent link.
    pub parent: LinkId,
    /// Child link.
    pub child: LinkId,
    /// Child frame in the parent frame at q = 0.
    pub origin: Pose,
    /// Unit axis in the joint (= child) frame.
    pub axis: Vec3,
    /// Limits (movable joints only).
    pub limit: Option<Limit>,
    /// Coupling to another joint, if any.
    pub mimic: Option<Mimic>,
}

impl Joint {
    /// Movable and not a mimic follower: a degree of freedom with its own actuator.
    pub fn is_actuated(&self) -> bool {
        self.kind != JointKind::Fixed && self.mimic.is_none()
    }
    /// Revolute or prismatic.
    pub fn is_movable(&self) -> bool {
        self.kind != JointKind::Fixed
    }
}

/// A compiled, validated URDF tree. Immutable; `Send + Sync`.
#[derive(Clone, Debug)]
pub struct KinematicTree {
    /// `<robot name>`.
    pub name: String,
    /// The file it came from (for error messages downstream).
    pub path: PathBuf,
    /// Links; index = [`LinkId`].
    pub links: Vec<Link>,
    /// Joints; index = [`JointId`], ordered so that every joint comes after the joint of its
    /// parent link (a topological order, root first).
    pub joints: Vec<Joint>,
    /// The single link with no parent.
    pub root: LinkId,
    /// For each link, the joint whose child it is (`None` for the root).
    pub parent_joint: Vec<Option<JointId>>,
}

impl KinematicTree {
    /// The collision meshes of every link (each once, in link order).
    pub fn meshes(&self) -> Vec<&super::mesh::Mesh> {
        let mut out: Vec<&super::mesh::Mesh> = Vec::new();
        for l in &self.links {
            for c in &l.collisions {
                if let Geometry::Mesh { mesh } = &c.geometry {
                    if !out.iter().any(|m| m.file == mesh.file) {
                        out.push(mesh);
                    }
                }
            }
        }
        out
    }

    /// Finds a link by name.
    pub fn link(&self, name: &str) -> Option<LinkId> {
        self.links.iter().position(|l| l.name == name).map(LinkId)
    }
    /// Finds a joint by name.
    pub fn joint(&self, name: &str) -> Option<JointId> {
        self.joints.iter().position(|j| j.name == name).map(JointId)
    }
    /// Link by id.
    pub fn link_ref(&self, id: LinkId) -> &Link {
        &self.links[id.0]
    }
    /// Joint by id.
    pub fn joint_ref(&self, id: JointId) -> &Joint {
        &self.joints[id.0]
    }
    /// Joints with their own actuator (movable, not mimic).
    pub fn actuated(&self) -> impl Iterator<Item = JointId> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(|(_, j)| j.is_actuated())
            .map(|(i, _)| JointId(i))
    }
    /// Mimic followers.
    pub fn coupled(&self) -> impl Iterator<Item = JointId> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(|(_, j)| j.mimic.is_some())
            .map(|(i, _)| JointId(i))
    }
    /// Sum of link masses, kg.
    pub fn total_mass(&self) -> f32 {
        self.links
            .iter()
            .filter_map(|l| l.inertial.as_ref())
            .map(|i| i.mass)
            .sum()
    }
    /// Full joint vector (one entry per joint, fixed joints 0) from values of the actuated
    /// joints; mimic joints follow their leaders exactly.
    pub fn expand(&self, actuated: &[(JointId, f32)]) -> Vec<f32> {
        let mut q = vec![0.0; self.joints.len()];
        for &(j, v) in actuated {
            q[j.0] = v;
        }
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(m) = j.mimic {
                q[i] = m.multiplier * q[m.leader.0] + m.offset;
            }
        }
        q
    }
    /// World pose of every link for joint values `q` (one per joint) with the root at `base`.
    pub fn forward_kinematics(&self, q: &[f32], base: Pose) -> Vec<Pose> {
        let mut poses = vec![Pose::IDENTITY; self.links.len()];
        poses[self.root.0] = base;
        for (i, j) in self.joints.iter().enumerate() {
            let motion = match j.kind {
                JointKind::Revolute => {
                    Pose::from_rotation(crate::math::Quat::from_axis_angle(j.axis, q[i]))
                }
                JointKind::Prismatic => Pose::from_translation(j.axis * q[i]),
                JointKind::Fixed => Pose::IDENTITY,
            };
            poses[j.child.0] = poses[j.parent.0] * j.origin * motion;
        }
        poses
    }
}

/// Largest magnitude of any URDF number (SI units): a hand or object beyond a kilometre, a
/// megagram or 1e6 of anything is a typo, and f32 (the physics) would turn 1e39 into inf.
pub const MAX_URDF_VALUE: f64 = 1e6;

fn finite3(v: [f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite() && x.abs() <= MAX_URDF_VALUE)
}

/// Deepest element nesting a URDF may have: hands nest 3 deep; the XML parser recurses per
/// level, so a file nested 100 000 deep would overflow the stack before any check ran.
pub const MAX_XML_DEPTH: usize = 64;

/// Element nesting depth of XML text (comments, declarations and CDATA skipped).
fn xml_depth(text: &str) -> usize {
    let b = text.as_bytes();
    let (mut depth, mut deepest, mut i) = (0usize, 0usize, 0usize);
    while let Some(off) = b[i..].iter().position(|&c| c == b'<') {
        i += off;
        let rest = &text[i..];
        let skip_to = |end: &str| rest.find(end).map(|k| i + k + end.len()).unwrap_or(b.len());
        if rest.starts_with("<!--") {
            i = skip_to("-->");
        } else if rest.starts_with("<![CDATA[") {
            i = skip_to("]]>");
        } else if rest.starts_with("<?") || rest.starts_with("<!") {
            i = skip_to(">");
        } else if rest.starts_with("</") {
            depth = depth.saturating_sub(1);
            i = skip_to(">");
        } else {
            let end = skip_to(">");
            if !text[..end].ends_with("/>") {
                depth += 1;
                deepest = deepest.max(depth);
            }
            i = end;
        }
        if i >= b.len() {
            break;
        }
    }
    deepest
}

fn pose_of(p: &urdf_rs::Pose, path: &Path, element: &str) -> Result<Pose> {
    if !finite3(p.xyz.0) || !finite3(p.rpy.0) {
        return Err(Error::invalid(
            path,
            element,
            format!("origin has a non-finite value or one beyond ±{MAX_URDF_VALUE:e}"),
        ));
    }
    Ok(pose_from_xyz_rpy(p.xyz.0, p.rpy.0))
}

fn geometry_of(
    g: &urdf_rs::Geometry,
    path: &Path,
    element: &str,
    opts: &UrdfOptions,
) -> Result<Geometry> {
    let pos = |v: f64, what: &str| -> Result<f32> {
        if v.is_finite() && v > 0.0 && v <= MAX_URDF_VALUE {
            Ok(v as f32)
        } else {
            Err(Error::invalid(
                path,
                element,
                format!("{what} must be a positive number up to {MAX_URDF_VALUE:e}, got {v}"),
            ))
        }
    };
    Ok(match g {
        urdf_rs::Geometry::Box { size } => Geometry::Box {
            size: Vec3::new(
                pos(size.0[0], "box size")?,
                pos(size.0[1], "box size")?,
                pos(size.0[2], "box size")?,
            ),
        },
        urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
            radius: pos(*radius, "cylinder radius")?,
            length: pos(*length, "cylinder length")?,
        },
        urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere {
            radius: pos(*radius, "sphere radius")?,
        },
        urdf_rs::Geometry::Capsule { .. } => return Err(Error::invalid(
            path,
            element,
            "<capsule> is not standard URDF (ROS/PyBullet reject it); use a cylinder plus spheres",
        )),
        urdf_rs::Geometry::Mesh { filename, scale } => Geometry::Mesh {
            mesh: std::sync::Arc::new(
                super::mesh::load(
                    filename,
                    path.parent().unwrap_or(Path::new(".")),
                    scale.map_or([1.0; 3], |s| s.0),
                    opts.mesh_decomposition,
                )
                .map_err(|why| Error::invalid(path, element, why))?,
            ),
        },
    })
}

/// A body's inertia tensor must be positive definite (all leading minors > 0) and satisfy the
/// triangle inequalities (each principal moment at most the sum of the other two): anything
/// else is no rigid body, and the solver would divide by it.
fn inertia_valid(i: &urdf_rs::Inertia) -> std::result::Result<(), String> {
    let (a, b, c) = (i.ixx, i.iyy, i.izz);
    let (d, e, f) = (i.ixy, i.ixz, i.iyz);
    let m2 = a * b - d * d;
    let m3 = a * (b * c - f * f) - d * (d * c - f * e) + e * (d * f - b * e);
    let scale = a.abs().max(b.abs()).max(c.abs()).max(f64::MIN_POSITIVE);
    if !(a > 0.0 && m2 > 1e-12 * scale * scale && m3 > 1e-12 * scale * scale * scale) {
        return Err(format!(
            "inertia (ixx {a}, iyy {b}, izz {c}, ixy {d}, ixz {e}, iyz {f}) is not positive definite: a link with mass needs a real inertia tensor"
        ));
    }
    let tol = 1e-6 * scale;
    if a > b + c + tol || b > a + c + tol || c > a + b + tol {
        return Err(format!(
            "inertia diagonal ({a}, {b}, {c}) violates the triangle inequality (each moment <= the sum of the other two)"
        ));
    }
    Ok(())
}

/// Parses and compiles a URDF file.
pub fn load(path: &Path) -> Result<KinematicTree> {
    let text = crate::error::read_to_string(path)?;
    compile_str(&text, path)
}

/// Compiles URDF text; `path` is used for error messages and relative mesh paths.
pub fn compile_str(text: &str, path: &Path) -> Result<KinematicTree> {
    compile_str_with(text, path, &UrdfOptions::default())
}

/// How a model wants its URDF compiled.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UrdfOptions {
    /// Collision meshes as convex decompositions (V-HACD) instead of their hulls.
    pub mesh_decomposition: bool,
}

/// Parses and compiles a URDF file with `opts`.
pub fn load_with(path: &Path, opts: &UrdfOptions) -> Result<KinematicTree> {
    let text = crate::error::read_to_string(path)?;
    compile_str_with(&text, path, opts)
}

/// Compiles URDF text with `opts`.
pub fn compile_str_with(text: &str, path: &Path, opts: &UrdfOptions) -> Result<KinematicTree> {
    let depth = xml_depth(text);
    if depth > MAX_XML_DEPTH {
        return Err(Error::parse(
            path,
            format!("elements nested {depth} deep (at most {MAX_XML_DEPTH}): not a URDF"),
        ));
    }
    let robot = urdf_rs::read_from_string(text)
        .map_err(|e| Error::parse(path, format!("not valid URDF: {e}")))?;
    compile_with(&robot, path, opts)
}

/// Compiles a parsed `urdf_rs::Robot`.
pub fn compile(robot: &urdf_rs::Robot, path: &Path) -> Result<KinematicTree> {
    compile_with(robot, path, &UrdfOptions::default())
}

/// Compiles a parsed `urdf_rs::Robot` with `opts`.
pub fn compile_with(
    robot: &urdf_rs::Robot,
    path: &Path,
    opts: &UrdfOptions,
) -> Result<KinematicTree> {
    if robot.links.is_empty() {
        return Err(Error::invalid(
            path,
            format!("robot '{}'", robot.name),
            "has no links",
        ));
    }
    let mut links = Vec::with_capacity(robot.links.len());
    // Name lookups through maps: a 20 000-link file once took 7.5 s in linear scans.
    let mut link_index: std::collections::HashMap<&str, usize> =
        std::collections::HashMap::with_capacity(robot.links.len());
    for l in &robot.links {
        let el = format!("link '{}'", l.name);
        if link_index.insert(l.name.as_str(), links.len()).is_some() {
            return Err(Error::invalid(path, el, "duplicate link name"));
        }
        let m = l.inertial.mass.value;
        let ine = &l.inertial.inertia;
        let inertia = [ine.ixx, ine.iyy, ine.izz, ine.ixy, ine.ixz, ine.iyz];
        if !(m.is_finite() && (0.0..=MAX_URDF_VALUE).contains(&m))
            || inertia
                .iter()
                .any(|v| !(v.is_finite() && v.abs() <= MAX_URDF_VALUE))
        {
            return Err(Error::invalid(
                path,
                el,
                format!(
                    "mass must be in [0, {MAX_URDF_VALUE:e}] kg and inertia finite within ±{MAX_URDF_VALUE:e}, got mass {m}"
                ),
            ));
        }
        let inertial = if m > 0.0 {
            if let Err(why) = inertia_valid(ine) {
                return Err(Error::invalid(path, el, why));
            }
            Some(Inertial {
                mass: m as f32,
                origin: pose_of(&l.inertial.origin, path, &el)?,
                inertia: inertia.map(|v| v as f32),
            })
        } else {
            None
        };
        let mut collisions = Vec::new();
        for (k, c) in l.collision.iter().enumerate() {
            let cel = format!("link '{}' collision {}", l.name, k);
            collisions.push(Shape {
                origin: pose_of(&c.origin, path, &cel)?,
                geometry: geometry_of(&c.geometry, path, &cel, opts)?,
            });
        }
        for (k, v) in l.visual.iter().enumerate() {
            let vel = format!("link '{}' visual {}", l.name, k);
            pose_of(&v.origin, path, &vel)?;
            // Visual meshes are not drawn (the renderer draws collision shapes): ignored.
        }
        links.push(Link {
            name: l.name.clone(),
            inertial,
            collisions,
        });
    }
    let find_link = |name: &str, el: &str| -> Result<LinkId> {
        link_index
            .get(name)
            .copied()
            .map(LinkId)
            .ok_or_else(|| Error::invalid(path, el, format!("refers to missing link '{name}'")))
    };
    // Raw joints in file order first; sorted topologically below.
    let mut raw = Vec::with_capacity(robot.joints.len());
    let mut joint_names = std::collections::HashSet::with_capacity(robot.joints.len());
    for j in &robot.joints {
        let el = format!("joint '{}'", j.name);
        if !joint_names.insert(j.name.as_str()) {
            return Err(Error::invalid(path, el, "duplicate joint name"));
        }
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            ref other => {
                return Err(Error::invalid(
                    path,
                    el,
                    format!(
                        "joint type {other:?} is not supported (use revolute, prismatic or fixed)"
                    ),
                ))
            }
        };
        let parent = find_link(&j.parent.link, &el)?;
        let child = find_link(&j.child.link, &el)?;
        if parent == child {
            return Err(Error::invalid(
                path,
                el,
                "parent and child are the same link",
            ));
        }
        let origin = pose_of(&j.origin, path, &el)?;
        let mut axis = Vec3::new(0.0, 0.0, 0.0);
        let mut limit = None;
        if kind != JointKind::Fixed {
            let a = j.axis.xyz.0;
            let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            if !finite3(a) || n < 1e-9 {
                return Err(Error::invalid(
                    path,
                    el,
                    format!("axis {a:?} must be finite and non-zero"),
                ));
            }
            axis = Vec3::new((a[0] / n) as f32, (a[1] / n) as f32, (a[2] / n) as f32);
            let l = &j.limit;
            if !(l.lower.is_finite()
                && l.upper.is_finite()
                && l.effort.is_finite()
                && l.velocity.is_finite())
            {
                return Err(Error::invalid(path, el, "limit has a non-finite value"));
            }
            if l.lower > l.upper {
                return Err(Error::invalid(
                    path,
                    el,
                    format!("lower {} > upper {}", l.lower, l.upper),
                ));
            }
            if l.effort < 0.0 || l.velocity < 0.0 {
                return Err(Error::invalid(
                    path,
                    el,
                    "effort and velocity limits must be >= 0",
                ));
            }
            limit = Some(Limit {
                lower: l.lower as f32,
                upper: l.upper as f32,
                effort: l.effort as f32,
                velocity: l.velocity as f32,
            });
        }
        raw.push((
            j,
            Joint {
                name: j.name.clone(),
                kind,
                parent,
                child,
                origin,
                axis,
                limit,
                mimic: None,
            },
        ));
    }
    // Tree shape: each link has at most one parent joint, exactly one root, no cycles.
    let mut parent_of: Vec<Option<usize>> = vec![None; links.len()];
    for (i, (_, j)) in raw.iter().enumerate() {
        if let Some(prev) = parent_of[j.child.0] {
            return Err(Error::invalid(
                path,
                format!("joint '{}'", j.name),
                format!(
                    "link '{}' already has parent joint '{}' (a link may have one parent)",
                    links[j.child.0].name, raw[prev].1.name
                ),
            ));
        }
        parent_of[j.child.0] = Some(i);
    }
    let roots: Vec<usize> = (0..links.len())
        .filter(|&l| parent_of[l].is_none())
        .collect();
    if roots.len() != 1 {
        let names: Vec<&str> = roots.iter().map(|&l| links[l].name.as_str()).collect();
        let what = if roots.is_empty() {
            "the joints form a loop (no root link)".to_string()
        } else {
            format!("several root links {names:?}; the links must form one tree")
        };
        return Err(Error::invalid(
            path,
            format!("robot '{}'", robot.name),
            what,
        ));
    }
    let root = LinkId(roots[0]);
    // Topological order by walking from the root; links never reached are in a cycle.
    let mut order = Vec::with_capacity(raw.len());
    let mut stack = vec![root.0];
    let mut seen = vec![false; links.len()];
    while let Some(l) = stack.pop() {
        if seen[l] {
            continue;
        }
        seen[l] = true;
        for (i, (_, j)) in raw.iter().enumerate().rev() {
            if j.parent.0 == l {
                order.push(i);
                stack.push(j.child.0);
            }
        }
    }
    if let Some(l) = (0..links.len()).find(|&l| !seen[l]) {
        return Err(Error::invalid(
            path,
            format!("link '{}'", links[l].name),
            "is part of a joint loop, not reachable from the root",
        ));
    }
    // Sort so a joint's parent joint precedes it (the DFS pushes in pre-order already).
    let mut new_index = vec![0usize; raw.len()];
    for (k, &i) in order.iter().enumerate() {
        new_index[i] = k;
    }
    let mut joints: Vec<Joint> = order.iter().map(|&i| raw[i].1.clone()).collect();
    for (k, &i) in order.iter().enumerate() {
        let (uj, j) = &raw[i];
        if let Some(m) = &uj.mimic {
            let el = format!("joint '{}'", j.name);
            let leader = raw
                .iter()
                .position(|(_, x)| x.name == m.joint)
                .ok_or_else(|| {
                    Error::invalid(
                        path,
                        &el,
                        format!("mimic refers to missing joint '{}'", m.joint),
                    )
                })?;
            if raw[leader].0.mimic.is_some() {
                return Err(Error::invalid(
                    path,
                    &el,
                    format!("mimics '{}', which is itself a mimic joint", m.joint),
                ));
            }
            if raw[leader].1.kind == JointKind::Fixed || j.kind == JointKind::Fixed {
                return Err(Error::invalid(path, &el, "mimic needs two movable joints"));
            }
            let multiplier = m.multiplier.unwrap_or(1.0);
            let offset = m.offset.unwrap_or(0.0);
            if !multiplier.is_finite() || !offset.is_finite() {
                return Err(Error::invalid(
                    path,
                    &el,
                    "mimic multiplier/offset must be finite",
                ));
            }
            joints[k].mimic = Some(Mimic {
                leader: JointId(new_index[leader]),
                multiplier: multiplier as f32,
                offset: offset as f32,
            });
        }
    }
    let mut parent_joint = vec![None; links.len()];
    for (k, j) in joints.iter().enumerate() {
        parent_joint[j.child.0] = Some(JointId(k));
    }
    // Movable links need mass for the dynamics.
    for j in &joints {
        if j.is_movable() && links[j.child.0].inertial.is_none() {
            return Err(Error::invalid(
                path,
                format!("link '{}'", links[j.child.0].name),
                "is moved by a joint but has no <inertial> mass > 0",
            ));
        }
    }
    Ok(KinematicTree {
        name: robot.name.clone(),
        path: path.to_path_buf(),
        links,
        joints,
        root,
        parent_joint,
    })
}

/// The collision shape of a primitive and the fix-up pose that maps it into the URDF
/// convention (URDF cylinders run along z, Rapier's along y).
pub fn shape_of(g: &Geometry) -> (rapier3d::geometry::SharedShape, Pose) {
    use rapier3d::geometry::SharedShape;
    match *g {
        Geometry::Box { size } => (
            SharedShape::cuboid(size.x / 2.0, size.y / 2.0, size.z / 2.0),
            Pose::IDENTITY,
        ),
        Geometry::Cylinder { radius, length } => (
            SharedShape::cylinder(length / 2.0, radius),
            Pose::from_rotation(crate::math::rotation_arc(
                crate::math::Vec3::Y,
                crate::math::Vec3::Z,
            )),
        ),
        Geometry::Sphere { radius } => (SharedShape::ball(radius), Pose::IDENTITY),
        Geometry::Mesh { ref mesh } if !mesh.parts.is_empty() => (
            SharedShape::compound(
                mesh.parts
                    .iter()
                    .filter_map(|(p, t)| SharedShape::convex_mesh(p.clone(), t))
                    .map(|s| (Pose::IDENTITY, s))
                    .collect(),
            ),
            Pose::IDENTITY,
        ),
        Geometry::Mesh { ref mesh } => (
            SharedShape::convex_mesh(mesh.points.clone(), &mesh.triangles)
                .or_else(|| SharedShape::convex_hull(&mesh.points))
                .expect("a mesh's hull was checked to have volume when its URDF was compiled"),
            Pose::IDENTITY,
        ),
    }
}

impl Shape {
    /// The collision shape and its world pose when its link frame is at `world_t_link`.
    pub fn placed(&self, world_t_link: Pose) -> (rapier3d::geometry::SharedShape, Pose) {
        let (shape, fix) = shape_of(&self.geometry);
        (shape, world_t_link * self.origin * fix)
    }
}

/// Distance between two shapes at their poses, m (0 when they touch or overlap).
pub fn distance(a: &Shape, world_t_a: Pose, b: &Shape, world_t_b: Pose) -> f32 {
    let ((sa, pa), (sb, pb)) = (a.placed(world_t_a), b.placed(world_t_b));
    crate::math::shape_distance(&pa, sa.as_ref(), &pb, sb.as_ref())
}

/// Penetration depth of two primitives placed in the world (0 when apart), m.
pub fn penetration(a: &Shape, world_t_a: Pose, b: &Shape, world_t_b: Pose) -> f32 {
    let ((sa, pa), (sb, pb)) = (a.placed(world_t_a), b.placed(world_t_b));
    rapier3d::parry::query::contact(&pa, sa.as_ref(), &pb, sb.as_ref(), 0.0)
        .ok()
        .flatten()
        .map(|c| (-c.dist).max(0.0))
        .unwrap_or(0.0)
}
