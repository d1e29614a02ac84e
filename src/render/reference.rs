//! A scene's human reference grasp at the end of closing. The references are not logged (every
//! sweep makes them again from the scene), so the picture makes the reference again the way
//! [`crate::execute::run_human_reference`] does — same world, same closing — and draws it like
//! a logged trial: links coloured per finger, the object orange, fixtures grey, contact-force
//! arrows.

use super::raster::{draw, Camera, Picture, RgbImage};
use super::trial::{add_shapes, facing, force_arrow, link_colour, FIXTURE, OBJECT};
use crate::error::Result;
use crate::math::Vec3;
use crate::model::urdf::LinkId;
use crate::model::{HandModel, Scene};
use crate::sim::contacts::{hand_object_contacts, HandContact};
use crate::sim::SimParams;

/// The human reference of one scene, made again and drawn at the end of closing.
pub struct ReferencePicture {
    /// Hand, object, fixtures and the contact-force arrows (5 mm/N, 5–60 mm).
    pub picture: Picture,
    /// The hand–object contacts the arrows show, world frame.
    pub contacts: Vec<HandContact>,
    /// The camera direction facing the grasp ([`facing`] the palm).
    pub view: Vec3,
}

impl ReferencePicture {
    /// Makes the reference of `scene` with `human` at `sim` (as a sweep does) and builds its
    /// picture.
    pub fn make(human: &HandModel, scene: &Scene, sim: &SimParams) -> Result<ReferencePicture> {
        let (mut w, pre, _) = crate::execute::human_reference_world(human, scene, sim)?;
        crate::sim::close::close(human, &mut w, pre, sim, |_| {});
        let contacts = hand_object_contacts(human, &w);
        let mut picture = Picture::default();
        for (f, p) in &scene.fixtures {
            add_shapes(&mut picture, &f.shapes, *p, FIXTURE, false);
        }
        add_shapes(
            &mut picture,
            &scene.object.shapes,
            w.object_pose(),
            OBJECT,
            true,
        );
        for (li, l) in human.tree.links.iter().enumerate() {
            let pose = w.link_pose(LinkId(li));
            add_shapes(
                &mut picture,
                &l.collisions,
                pose,
                link_colour(human, li),
                true,
            );
        }
        for c in contacts.iter().filter(|c| c.force_n > 0.0) {
            picture.arrow(force_arrow(
                Vec3::from(c.point),
                Vec3::from(c.normal),
                c.force_n,
            ));
        }
        let view = facing(w.link_pose(human.palm));
        Ok(ReferencePicture {
            picture,
            contacts,
            view,
        })
    }

    /// The picture from each camera direction in `views` (from the eye towards the scene;
    /// none: the one facing the grasp), side by side with 2 px gaps, each `width` × `height`,
    /// framing the hand and the object.
    pub fn strip(&self, views: &[Vec3], width: usize, height: usize) -> RgbImage {
        let views = if views.is_empty() {
            vec![self.view]
        } else {
            views.to_vec()
        };
        let (centre, radius) = self.picture.focus_sphere();
        let gap = 2;
        let n = views.len();
        let mut out = RgbImage::filled(n * width + (n - 1) * gap, height, [255, 255, 255]);
        for (i, v) in views.iter().enumerate() {
            let cam = Camera::framing(centre, radius, *v, width, height);
            out.blit(&draw(&self.picture, &cam), i * (width + gap), 0);
        }
        out
    }
}
