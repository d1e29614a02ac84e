//! `graspmap hand init`: a hand folder scaffolded from a bare URDF's kinematic tree — the palm
//! link, the finger chains and their tips, flexion vs abduction joints, a proposed SPEC palm
//! frame, a `power` and a `precision` preshape and a mapping of the six grasps — with every
//! inferred value and the rule behind it listed for review (`review.json`, which `validate`
//! reports until it is deleted).
//!
//! Rules (all at the zero configuration, clamped to the limits, mimic joints following):
//! * palm link: the lowest common ancestor of every leaf link reached through a movable joint
//!   (where the finger chains branch);
//! * fingers: one per subtree of the palm link that holds a movable joint; links on no finger
//!   (and fixed subtrees of the palm) form the `palm`; a finger's tip is the point of its
//!   collision shapes farthest from its first joint;
//! * palm normal: when the fingers point out of the palm (within 45° of the plane's normal,
//!   Barrett-like), the normal of the plane through the finger bases, on the fingertips' side;
//!   when they lie along it (anthropomorphic), the direction the finger joints flex the tips to
//!   over their larger range (Σ sign · axis × finger direction over the joints within 45° of the
//!   overall sum, so a thumb folded beside the palm does not tilt it); with two fingers or collinear
//!   bases, the mean finger direction (base → tip);
//! * a revolute joint whose axis is within 45° of the palm normal, or of its finger's direction
//!   (a twist that turns the flexion plane), is abduction, any other
//!   movable joint closes the hand, towards the limit whose motion takes its fingertip to the
//!   palm-normal side and in towards the grasp axis (the palm normal through the finger bases'
//!   centroid): the sign of (δ·n − δ·r̂), δ the tip's motion, r̂ its outward direction from the axis;
//! * palm frame: origin at the centre of the palm's top face (the palm links' collision corners
//!   within 5 mm of the outermost along the normal); +x the mean flexion axis (sign-aligned), or for sliders normal × slide
//!   direction; a 3 × 3-cell palm pad (a 2 mm box) is added on the palm surface.

use crate::error::{Error, Result};
use crate::grasp::GraspType;
use crate::math::{Pose, Quat, Vec3};
use crate::model::urdf::{JointKind, KinematicTree, LinkId};
use serde_json::{json, Value};
use std::f32::consts::FRAC_1_SQRT_2;
use std::path::Path;

/// What `hand init` writes.
#[derive(Clone, Debug)]
pub struct Scaffold {
    /// File name of the URDF in the hand folder.
    pub urdf_file: String,
    /// The user's URDF with the palm frame and palm pad links added (relative mesh paths, and
    /// `package://` paths found in the source folder's own `packages/`, made absolute, so the
    /// copy finds them).
    pub urdf: String,
    /// `hand.json`.
    pub hand_json: Value,
    /// `preshapes.json`.
    pub preshapes_json: Value,
    /// `mapping.json`.
    pub mapping_json: Value,
    /// Every inferred decision, with its rule, for the user to review.
    pub review: Vec<String>,
    /// Finger names, palm first.
    pub fingers: Vec<String>,
    /// The palm link found.
    pub palm_link: String,
    /// Joints classed as abduction.
    pub abduction: Vec<String>,
    /// Joints that close the hand, with their closing limit.
    pub closing: Vec<(String, f32)>,
}

/// The name of the palm-frame link `hand init` adds.
pub const PALM_FRAME: &str = "graspmap_palm";
/// The name of the palm-pad link `hand init` adds.
pub const PALM_PAD: &str = "graspmap_palm_pad";

fn subtree(tree: &KinematicTree, root: LinkId) -> Vec<LinkId> {
    let mut out = vec![root];
    let mut i = 0;
    while i < out.len() {
        let l = out[i];
        for j in &tree.joints {
            if j.parent == l {
                out.push(j.child);
            }
        }
        i += 1;
    }
    out
}

fn path_to_root(tree: &KinematicTree, mut l: LinkId) -> Vec<LinkId> {
    let mut p = vec![l];
    while let Some(j) = tree.parent_joint[l.0] {
        l = tree.joints[j.0].parent;
        p.push(l);
    }
    p.reverse();
    p
}

/// Scaffolds a hand folder's files from the URDF at `urdf_path`.
pub fn scaffold(urdf_path: &Path) -> Result<Scaffold> {
    let tree = crate::model::urdf::load(urdf_path)?;
    let bad = |why: String| Error::parse(urdf_path, why);
    let text = crate::error::read_to_string(urdf_path)?;
    let movable_path = |l: LinkId| {
        let mut l = l;
        while let Some(j) = tree.parent_joint[l.0] {
            if tree.joints[j.0].is_movable() {
                return true;
            }
            l = tree.joints[j.0].parent;
        }
        false
    };
    let has_child = |l: LinkId| tree.joints.iter().any(|j| j.parent == l);
    let leaves: Vec<LinkId> = (0..tree.links.len())
        .map(LinkId)
        .filter(|&l| !has_child(l) && movable_path(l))
        .collect();
    if leaves.is_empty() {
        return Err(bad(
            "no movable joint: a hand needs at least one finger joint".into(),
        ));
    }
    // Palm: lowest common ancestor of the moving leaves.
    let paths: Vec<Vec<LinkId>> = leaves.iter().map(|&l| path_to_root(&tree, l)).collect();
    let mut palm = tree.root;
    for d in 0.. {
        let Some(c) = paths[0].get(d) else { break };
        if paths.iter().all(|p| p.get(d) == Some(c)) {
            palm = *c;
        } else {
            break;
        }
    }
    // A single chain: its LCA is the leaf; the palm is then the parent of its first movable joint.
    if leaves.len() == 1 {
        let p = &paths[0];
        if let Some(k) = p
            .iter()
            .position(|&l| tree.parent_joint[l.0].is_some_and(|j| tree.joints[j.0].is_movable()))
        {
            palm = p[k.saturating_sub(1)];
        }
    }
    // Fingers.
    let mut fingers: Vec<(String, Vec<LinkId>)> = Vec::new();
    let mut on_finger = vec![false; tree.links.len()];
    for j in tree.joints.iter().filter(|j| j.parent == palm) {
        let sub = subtree(&tree, j.child);
        let moves = sub
            .iter()
            .any(|&l| tree.parent_joint[l.0].is_some_and(|jj| tree.joints[jj.0].is_movable()));
        if moves {
            for &l in &sub {
                on_finger[l.0] = true;
            }
            fingers.push((tree.links[j.child.0].name.clone(), sub));
        }
    }
    let palm_links: Vec<LinkId> = (0..tree.links.len())
        .map(LinkId)
        .filter(|l| !on_finger[l.0])
        .collect();
    // Zero configuration (clamped), mimic followers following.
    let mut q0: Vec<f32> = tree
        .joints
        .iter()
        .map(|j| j.limit.map_or(0.0, |l| 0.0f32.clamp(l.lower, l.upper)))
        .collect();
    // Mimic followers follow their leaders: the tree's own expansion of the actuated values.
    let expand = |q: &mut Vec<f32>| {
        let actuated: Vec<(crate::model::JointId, f32)> = (0..q.len())
            .filter(|&i| tree.joints[i].is_actuated())
            .map(|i| (crate::model::JointId(i), q[i]))
            .collect();
        *q = tree.expand(&actuated);
    };
    expand(&mut q0);
    let fk = |q: &[f32]| -> Vec<Pose> {
        let w = tree.forward_kinematics(q, Pose::IDENTITY);
        let inv = w[palm.0].inverse();
        w.iter().map(|p| inv * *p).collect()
    };
    let p0 = fk(&q0);
    let corners = |l: LinkId, poses: &[Pose]| -> Vec<Vec3> {
        tree.links[l.0]
            .collisions
            .iter()
            .flat_map(|s| {
                let (lo, hi) = crate::model::object::shape_bounds(s);
                (0..8).map(move |i| {
                    Vec3::new(
                        if i & 1 == 0 { lo.x } else { hi.x },
                        if i & 2 == 0 { lo.y } else { hi.y },
                        if i & 4 == 0 { lo.z } else { hi.z },
                    )
                })
            })
            .map(|c| poses[l.0].transform_point(c))
            .collect()
    };
    // Per finger: base (first joint's origin), tip (link, point in link frame).
    struct F {
        name: String,
        links: Vec<LinkId>,
        base: Vec3,
        tip_link: LinkId,
        tip_local: Vec3,
    }
    let mut fs = Vec::new();
    for (name, links) in &fingers {
        let base = p0[links[0].0].translation;
        let mut best = (f32::NEG_INFINITY, links[0], Vec3::ZERO);
        for &l in links {
            for c in corners(l, &p0) {
                let d = (c - base).length();
                if d > best.0 {
                    best = (d, l, p0[l.0].inverse().transform_point(c));
                }
            }
        }
        if best.0 == f32::NEG_INFINITY {
            best = (0.0, *links.last().unwrap(), Vec3::ZERO);
        }
        fs.push(F {
            name: name.clone(),
            links: links.clone(),
            base,
            tip_link: best.1,
            tip_local: best.2,
        });
    }
    let tip = |f: &F, poses: &[Pose]| poses[f.tip_link.0].transform_point(f.tip_local);
    let mut review = Vec::new();
    review.push(format!(
        "palm link '{}': the lowest common ancestor of the {} moving leaf links (where the finger chains branch)",
        tree.links[palm.0].name,
        leaves.len()
    ));
    // Palm normal.
    // Finger direction: base → centre of the tip link's collision box (the farthest corner
    // alone would tilt it by the finger's thickness).
    let dirs: Vec<Vec3> = fs
        .iter()
        .map(|f| {
            let c = corners(f.tip_link, &p0);
            let mid = c.iter().fold(Vec3::ZERO, |a, b| a + *b) / c.len().max(1) as f32;
            (mid - f.base).normalize_or_zero()
        })
        .collect();
    let mean_dir = dirs
        .iter()
        .fold(Vec3::ZERO, |a, b| a + *b)
        .normalize_or(Vec3::Z);
    let bases: Vec<Vec3> = fs.iter().map(|f| f.base).collect();
    let centroid = bases.iter().fold(Vec3::ZERO, |a, b| a + *b) / bases.len().max(1) as f32;
    let plane_normal = {
        // Largest cross product of base differences: the best-conditioned plane through them.
        let mut best = (0.0f32, Vec3::ZERO, 0.0f32);
        for i in 0..bases.len() {
            for j in i + 1..bases.len() {
                for k in j + 1..bases.len() {
                    let (a, b) = (bases[j] - bases[i], bases[k] - bases[i]);
                    let c = a.cross(b);
                    let scale = a.length().max(b.length()).powi(2).max(1e-12);
                    if c.length() / scale > best.0 {
                        best = (c.length() / scale, c, scale);
                    }
                }
            }
        }
        (best.0 > 0.05).then(|| best.1.normalize())
    };
    // Flexion direction: for every revolute finger joint that is not a twist about its finger
    // (axis a, finger direction d), the way its larger range moves the tip, sign · a × d.
    let flexion_normal = {
        let mut votes = Vec::new();
        for (f, d) in fs.iter().zip(&dirs) {
            for j in tree.joints.iter() {
                if !j.is_actuated() || j.kind != JointKind::Revolute || !f.links.contains(&j.child)
                {
                    continue;
                }
                let a = (p0[j.child.0].rotation * j.axis).normalize_or_zero();
                if a.dot(*d).abs() > 0.5 {
                    continue;
                }
                let lim = j.limit.expect("movable joints have limits");
                let sign = if lim.upper.abs() >= lim.lower.abs() {
                    1.0
                } else {
                    -1.0
                };
                votes.push(a.cross(*d).normalize_or_zero() * sign);
            }
        }
        // The consensus of the joints that agree (within 45°) with the overall sum: a thumb
        // folded beside the palm flexes across it and would tilt the normal.
        let sum = votes.iter().fold(Vec3::ZERO, |s, v| s + *v);
        let agree = votes
            .iter()
            .filter(|v| v.dot(sum.normalize_or_zero()) > FRAC_1_SQRT_2)
            .fold(Vec3::ZERO, |s, v| s + *v);
        (agree.length() > 0.5).then(|| agree.normalize())
    };
    let n = match (plane_normal, flexion_normal) {
        // Fingers that stick out of the palm (Barrett-like): the plane through their bases.
        (Some(pn), _) if pn.dot(mean_dir).abs() > FRAC_1_SQRT_2 => {
            let pn = if pn.dot(mean_dir) < 0.0 { -pn } else { pn };
            review.push(format!("palm normal {:?} (palm-link frame): the normal of the plane through the {} finger bases, on the fingertips' side (the fingers point out of the palm)", round3(pn), fs.len()));
            pn
        }
        // Fingers that lie along the palm (anthropomorphic): where they flex to.
        (_, Some(fl)) => {
            review.push(format!("palm normal {:?} (palm-link frame): the direction the finger joints flex the fingertips to over their larger range (the fingers lie along the palm)", round3(fl)));
            fl
        }
        (Some(pn), None) => {
            let pn = if pn.dot(mean_dir) < 0.0 { -pn } else { pn };
            review.push(format!("palm normal {:?} (palm-link frame): the normal of the plane through the {} finger bases, on the fingertips' side", round3(pn), fs.len()));
            pn
        }
        (None, None) => {
            review.push(format!("palm normal {:?} (palm-link frame): the mean finger direction (fewer than three finger bases, or collinear ones)", round3(mean_dir)));
            mean_dir
        }
    };
    // Grasp centre: on the normal through the base centroid, at the mean fingertip height.
    let h = fs
        .iter()
        .map(|f| (tip(f, &p0) - centroid).dot(n))
        .sum::<f32>()
        / fs.len().max(1) as f32;
    let centre = centroid + n * h.max(0.0);
    // Joint classes and closing directions.
    let mut abduction = Vec::new();
    let mut closing: Vec<(String, f32)> = Vec::new();
    let mut flex_axes: Vec<Vec3> = Vec::new();
    let mut slide_axes: Vec<Vec3> = Vec::new();
    for f in &fs {
        for (ji, j) in tree.joints.iter().enumerate() {
            if !j.is_actuated() || !f.links.contains(&j.child) {
                continue;
            }
            let lim = j.limit.expect("movable joints have limits");
            let axis_palm = (p0[j.child.0].rotation * j.axis).normalize_or_zero();
            if j.kind == JointKind::Revolute && axis_palm.dot(n).abs() > FRAC_1_SQRT_2 {
                abduction.push(j.name.clone());
                continue;
            }
            // A rotation about the finger's own direction (the Allegro's base joints) moves the
            // straight finger's tip nowhere: it turns the flexion plane, like an abduction.
            let fdir = dirs[fs.iter().position(|g| std::ptr::eq(g, f)).expect("finger")];
            if j.kind == JointKind::Revolute && axis_palm.dot(fdir).abs() > FRAC_1_SQRT_2 {
                abduction.push(j.name.clone());
                continue;
            }
            let eps = 0.02 * (lim.upper - lim.lower).max(1e-6);
            let step = if q0[ji] + eps <= lim.upper { eps } else { -eps };
            let mut q1 = q0.clone();
            q1[ji] += step;
            expand(&mut q1);
            // Closing moves the tip to the palm-normal side and/or in towards the grasp axis.
            let t0 = tip(f, &p0);
            let delta = (tip(f, &fk(&q1)) - t0) * step.signum();
            let out = (t0 - centre) - n * (t0 - centre).dot(n);
            let score = delta.normalize_or_zero().dot(n)
                - delta.normalize_or_zero().dot(out.normalize_or_zero());
            let closes_up = score > 0.0;
            // The leader's range that keeps every mimic follower within its own limits.
            let (mut lo, mut hi) = (lim.lower, lim.upper);
            for fj in tree.joints.iter() {
                if let (Some(m), Some(fl)) = (fj.mimic, fj.limit) {
                    if m.leader.0 == ji && m.multiplier != 0.0 {
                        let a = (fl.lower - m.offset) / m.multiplier;
                        let b = (fl.upper - m.offset) / m.multiplier;
                        lo = lo.max(a.min(b));
                        hi = hi.min(a.max(b));
                    }
                }
            }
            closing.push((j.name.clone(), if closes_up { hi } else { lo }));
            match j.kind {
                JointKind::Prismatic => slide_axes.push(axis_palm),
                _ => flex_axes.push(axis_palm),
            }
        }
    }
    if closing.is_empty() {
        return Err(bad(
            "no joint closes the hand: every movable joint's axis is along the palm normal".into(),
        ));
    }
    review.push(format!("abduction joints (revolute, axis within 45° of the palm normal; not in the closing synergy, open at 0): {}", if abduction.is_empty() { "none".into() } else { abduction.join(", ") }));
    review.push(format!("closing joints (to the limit that moves the fingertip to the palm-normal side and in towards the grasp axis through {:?} m): {}", round3(centre), closing.iter().map(|(j, t)| format!("{j} → {t:.3}")).collect::<Vec<_>>().join(", ")));
    // Palm frame.
    let x = if !flex_axes.is_empty() {
        let first = flex_axes[0];
        flex_axes
            .iter()
            .map(|a| if a.dot(first) < 0.0 { -*a } else { *a })
            .fold(Vec3::ZERO, |s, a| s + a)
    } else {
        n.cross(slide_axes[0])
    };
    let x = (x - n * x.dot(n)).normalize_or(n.any_orthonormal_vector());
    let y = n.cross(x);
    let palm_corners: Vec<Vec3> = palm_links.iter().flat_map(|&l| corners(l, &p0)).collect();
    let surface = palm_corners
        .iter()
        .map(|c| c.dot(n))
        .fold(f32::NEG_INFINITY, f32::max);
    let surface = if surface.is_finite() {
        surface
    } else {
        centroid.dot(n)
    };
    // The palm's top face: its collision corners within 5 mm of the surface; the frame sits at
    // the centre of their footprint (else below the finger bases' centroid).
    let top: Vec<Vec3> = palm_corners
        .iter()
        .copied()
        .filter(|c| c.dot(n) >= surface - 0.005)
        .collect();
    let (fx, fy) = top.iter().fold(
        (
            (f32::INFINITY, f32::NEG_INFINITY),
            (f32::INFINITY, f32::NEG_INFINITY),
        ),
        |((x0, x1), (y0, y1)), c| {
            (
                (x0.min(c.dot(x)), x1.max(c.dot(x))),
                (y0.min(c.dot(y)), y1.max(c.dot(y))),
            )
        },
    );
    let (origin, sx, sy) = if top.is_empty() {
        (centroid - n * centroid.dot(n) + n * surface, 0.02, 0.02)
    } else {
        (
            x * ((fx.0 + fx.1) / 2.0) + y * ((fy.0 + fy.1) / 2.0) + n * surface,
            ((fx.1 - fx.0) * 0.8).clamp(0.01, 0.2),
            ((fy.1 - fy.0) * 0.8).clamp(0.01, 0.2),
        )
    };
    let rot = Quat::from_mat3(&glam::Mat3::from_cols(x, y, n)).normalize();
    review.push(format!("palm frame '{PALM_FRAME}' (added, fixed to '{}'): origin {:?} m at the centre of the palm's top face (its collision corners within 5 mm of the surface along the normal), +z the palm normal, +x {} ; check it against SPEC §2 (origin at the palm surface centre, +x along the flexion axes)", tree.links[palm.0].name, round3(origin), if flex_axes.is_empty() { "normal × slide direction" } else { "the mean flexion axis" }));
    review.push(format!("palm pad '{PALM_PAD}' (added): a 2 mm box {:.0} × {:.0} mm (80 % of the top face) on the palm surface with 3 × 3 cells; a real hand's tactile layout belongs here", sx * 1e3, sy * 1e3));
    // The URDF copy: add the palm frame and pad, make relative mesh paths absolute.
    let urdf_dir = urdf_path.parent().unwrap_or(Path::new("."));
    let mut out_text = String::new();
    let mut rest = text.as_str();
    while let Some(i) = rest.find("filename=\"") {
        let (head, tail) = rest.split_at(i + "filename=\"".len());
        out_text.push_str(head);
        let end = tail.find('"').unwrap_or(tail.len());
        let f = &tail[..end];
        // A package found only in the source folder's own `packages/` would be lost with the
        // copy: such a path is made absolute like a relative one (a package on
        // `--package-path` / `ROS_PACKAGE_PATH` stays `package://`, portable).
        let local_package = f.starts_with("package://")
            && super::mesh::resolve(f, urdf_dir)
                .is_ok_and(|p| p.starts_with(urdf_dir.join("packages")));
        if local_package {
            let p = super::mesh::resolve(f, urdf_dir).expect("checked");
            let abs = std::fs::canonicalize(&p).unwrap_or(p);
            out_text.push_str(&abs.display().to_string());
        } else if f.starts_with("package://") || f.starts_with('/') || f.starts_with("file:///") {
            out_text.push_str(f);
        } else {
            let rel = f.strip_prefix("file://").unwrap_or(f);
            let abs = std::fs::canonicalize(urdf_dir.join(rel)).unwrap_or(urdf_dir.join(rel));
            out_text.push_str(&abs.display().to_string());
        }
        rest = &tail[end..];
    }
    out_text.push_str(rest);
    let rpy = crate::math::rpy_of(rot);
    let added = format!(
        r#"  <!-- Added by graspmap hand init (review): the SPEC palm frame and a palm pad. -->
  <link name="{PALM_FRAME}"/>
  <joint name="{PALM_FRAME}_joint" type="fixed">
    <parent link="{palm}"/><child link="{PALM_FRAME}"/>
    <origin xyz="{} {} {}" rpy="{} {} {}"/>
  </joint>
  <link name="{PALM_PAD}">
    <collision><origin xyz="0 0 -0.001"/><geometry><box size="{sx} {sy} 0.002"/></geometry></collision>
  </link>
  <joint name="{PALM_PAD}_joint" type="fixed">
    <parent link="{PALM_FRAME}"/><child link="{PALM_PAD}"/>
  </joint>
</robot>"#,
        origin.x,
        origin.y,
        origin.z,
        rpy[0],
        rpy[1],
        rpy[2],
        palm = tree.links[palm.0].name
    );
    let Some(close_tag) = out_text.rfind("</robot>") else {
        return Err(bad("no closing </robot> tag".into()));
    };
    out_text.replace_range(close_tag..close_tag + "</robot>".len(), &added);
    // hand.json.
    let mut finger_map = serde_json::Map::new();
    let mut palm_names: Vec<String> = palm_links
        .iter()
        .map(|l| tree.links[l.0].name.clone())
        .collect();
    palm_names.push(PALM_FRAME.into());
    palm_names.push(PALM_PAD.into());
    finger_map.insert("palm".into(), json!(palm_names));
    let mut order = vec!["palm".to_string()];
    for f in &fs {
        finger_map.insert(
            f.name.clone(),
            json!(f
                .links
                .iter()
                .map(|l| tree.links[l.0].name.clone())
                .collect::<Vec<_>>()),
        );
        order.push(f.name.clone());
    }
    review.push(format!(
        "fingers (one per moving subtree of the palm link, named by its first link): {}",
        order[1..].join(", ")
    ));
    // Sliders: the default gains are rotational (N·m/rad); a jaw needs N/m — full effort at
    // 5 mm hold error, closing damping that reaches the effort at the closing speed.
    let mut slider_gains = serde_json::Map::new();
    for j in tree
        .joints
        .iter()
        .filter(|j| j.kind == JointKind::Prismatic)
    {
        let lim = j.limit.expect("movable");
        let e = if lim.effort > 0.0 { lim.effort } else { 10.0 };
        let v = if lim.velocity > 0.0 {
            lim.velocity
        } else {
            0.1
        };
        let k = e / 0.005;
        slider_gains.insert(
            j.name.clone(),
            json!({ "hold_stiffness": k, "hold_damping": 0.05 * k.sqrt() * 2.0, "close_damping": e / v }),
        );
    }
    if !slider_gains.is_empty() {
        review.push(format!("slider gains (N/m, N·s/m) of {}: full effort at 5 mm hold error, closing damping = effort / URDF velocity", slider_gains.keys().cloned().collect::<Vec<_>>().join(", ")));
    }
    let cell = [sx / 3.0, sy / 3.0];
    let rows: Vec<Value> = [-1.0f32, 0.0, 1.0]
        .iter()
        .map(|r| json!({ "y": r * cell[1], "x": [-cell[0], 0.0, cell[0]] }))
        .collect();
    let urdf_file = urdf_path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_else(|| "hand.urdf".into());
    let hand_json = json!({
        "version": 1,
        "description": format!("Scaffolded by graspmap hand init from {}: review every value listed in review.json, then delete it.", urdf_path.display()),
        "urdf": urdf_file,
        "palm_link": PALM_FRAME,
        "finger_order": order,
        "fingers": finger_map,
        "palm_pad": "palm",
        "pads": [ { "name": "palm", "link": PALM_PAD, "cell_size": cell, "rows": rows } ],
        "tactile_threshold_n": 0.2,
        "joint_torque_threshold_nm": 0.1,
        "joint_gains": slider_gains
    });
    // Preshapes: power (open at zero, close every closing joint to its limit at the URDF speed and
    // effort) and precision (closing joints 40 % of the way already).
    let close: Vec<Value> = closing
        .iter()
        .map(|(j, target)| {
            let lim = tree.joints[tree.joint(j).expect("a joint of the tree").0]
                .limit
                .expect("movable");
            json!({ "joint": j, "target": target, "velocity": if lim.velocity > 0.0 { lim.velocity.min(2.0) } else { 1.0 }, "stall_torque_nm": if lim.effort > 0.0 { lim.effort } else { 1.0 } })
        })
        .collect();
    let actuated: Vec<(usize, &crate::model::urdf::Joint)> = tree
        .joints
        .iter()
        .enumerate()
        .filter(|(_, j)| j.is_actuated())
        .collect();
    let open_at = |frac: f32| -> serde_json::Map<String, Value> {
        actuated
            .iter()
            .map(|(i, j)| {
                let base = q0[*i];
                let v = match closing.iter().find(|(c, _)| c == &j.name) {
                    Some((_, t)) => base + (t - base) * frac,
                    None => base,
                };
                (j.name.clone(), json!(v))
            })
            .collect()
    };
    let preshapes_json = json!({
        "version": 1,
        "preshapes": {
            "power": { "description": "inferred: all closing joints open at zero, close to their limits (URDF velocity, capped at 2, and effort as stall torque)", "open": open_at(0.0), "close": close },
            "precision": { "description": "inferred: closing joints already 40 % closed (a fingertip aperture), then close as power", "open": open_at(0.4), "close": close },
        }
    });
    // Precision reach along the palm normal: the standoff of the non-volar grasps.
    let mut qp = q0.clone();
    for (j, t) in &closing {
        let i = tree.joint(j).expect("a joint").0;
        qp[i] = q0[i] + (t - q0[i]) * 0.4;
    }
    expand(&mut qp);
    let pp = fk(&qp);
    let reach = fs
        .iter()
        .map(|f| (tip(f, &pp) - origin).dot(n))
        .fold(0.0f32, f32::max);
    let standoff = ((reach + 0.005) * 1000.0).round() / 1000.0;
    let mut grasps = serde_json::Map::new();
    for g in GraspType::ALL {
        let v = if g.human_volar() {
            json!({ "preshape": "power", "volar": true })
        } else {
            json!({ "preshape": "precision", "volar": false, "standoff_m": standoff, "grasp_centre_xy_m": [0.0, 0.0] })
        };
        grasps.insert(g.id().to_string(), v);
    }
    review.push(format!("mapping: volar grasps (1, 2, 4, 10: SPEC §1) → power with the palm-tactile loop; Pinch and Precision Disc → precision, standoff {standoff} m (the precision fingertips' reach along the palm normal + 5 mm), grasp centre [0, 0]"));
    let mapping_json = json!({ "version": 1, "grasps": grasps });
    Ok(Scaffold {
        urdf_file,
        urdf: out_text,
        hand_json: f32_digits(hand_json),
        preshapes_json: f32_digits(preshapes_json),
        mapping_json: f32_digits(mapping_json),
        review,
        fingers: order,
        palm_link: tree.links[palm.0].name.clone(),
        abduction,
        closing,
    })
}

/// Every number as the shortest decimal of its f32 value (the model's precision): the files a
/// user reviews read 0.7, not 0.699999988079071.
fn f32_digits(v: Value) -> Value {
    match v {
        Value::Number(n) if n.is_f64() => {
            let x = n.as_f64().unwrap_or(0.0) as f32;
            format!("{x}")
                .parse::<f64>()
                .map(|x| json!(x))
                .unwrap_or(Value::Number(n))
        }
        Value::Array(a) => Value::Array(a.into_iter().map(f32_digits).collect()),
        Value::Object(o) => Value::Object(o.into_iter().map(|(k, v)| (k, f32_digits(v))).collect()),
        other => other,
    }
}

fn round3(v: Vec3) -> [f32; 3] {
    [v.x, v.y, v.z].map(|c| (c * 1000.0).round() / 1000.0)
}
