//! The seed paper's Fig. 2 for a sweep: per hand, a row of its perfect-data grasps at the end
//! of closing, and under it the contact comparison (robot vs human contacts and VFs in the
//! object frame). Drawn from the sweep's logs alone.

use super::font::{draw_text, text_width};
use super::raster::RgbImage;
use super::trial::{LoggedTrial, HUMAN, ROBOT};
use crate::error::{io_err, Error, Result};
use crate::execute::TrialSpec;
use crate::grasp::GraspType;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Cell size of the figure, px.
pub const CELL: (usize, usize) = (200, 150);

/// The perfect-data logs of a sweep folder (`DIR/logs/*.mcap`, condition `none`, repeat 0),
/// with their trial specs, in file-name order.
pub fn perfect_data_logs(dir: &Path) -> Result<Vec<(PathBuf, TrialSpec)>> {
    let logs = dir.join("logs");
    let rd = std::fs::read_dir(&logs).map_err(|e| io_err(&logs, e))?;
    let mut files: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    let mut out = Vec::new();
    for f in files {
        let log = crate::log::read::read_log(&f)?;
        let plan: TrialSpec = serde_json::from_str(&log.metadata["trial_plan"])
            .map_err(|e| Error::parse(&f, format!("metadata trial_plan: {e}")))?;
        if plan.condition == "none" && plan.repeat == 0 && plan.object_error.rho_m == 0.0 {
            out.push((f, plan));
        }
    }
    Ok(out)
}

fn rgb(c: [f32; 3]) -> [u8; 3] {
    c.map(|v| (v * 255.0).round() as u8)
}

/// Draws the figure of these trial logs (hands in name order, grasps by number); none is an
/// error saying the sweep needs logs.
pub fn figure_of(logs: &[(PathBuf, TrialSpec)]) -> Result<RgbImage> {
    let trials: Vec<(String, LoggedTrial)> = logs
        .par_iter()
        .map(|(f, plan)| {
            let t = LoggedTrial::from_log(&crate::log::read::read_log(f)?)?;
            Ok((plan.hand.clone(), t))
        })
        .collect::<Result<_>>()?;
    let refs: Vec<(&str, &LoggedTrial)> = trials.iter().map(|(h, t)| (h.as_str(), t)).collect();
    figure_of_trials(&refs)
}

/// Draws the figure of trials already read, each with its hand's name.
pub fn figure_of_trials(trials: &[(&str, &LoggedTrial)]) -> Result<RgbImage> {
    if trials.is_empty() {
        return Err(Error::Usage(
            "no perfect-data trial logs (condition 'none') in logs/; run the sweep with logs"
                .into(),
        ));
    }
    // (hand, grasp, execution, comparison) per trial, drawn in parallel, placed in order.
    let cells: Vec<(String, GraspType, RgbImage, RgbImage)> = trials
        .par_iter()
        .map(|(hand, t)| -> Result<_> {
            let bad = |why: &str| Error::Sim(format!("figure: trial {}: {why}", t.id));
            let grasp = t
                .grasp()
                .ok_or_else(|| bad("the scene names no grasp type"))?;
            let closed = t
                .key_frame("closed")
                .ok_or_else(|| bad("no end of closing in the log"))?;
            let cam = t.camera_for(std::slice::from_ref(&closed), CELL.0, CELL.1);
            Ok((
                hand.to_string(),
                grasp,
                t.draw(&closed, &cam),
                t.comparison(CELL.0, CELL.1),
            ))
        })
        .collect::<Result<_>>()?;
    let mut hands: Vec<String> = cells.iter().map(|c| c.0.clone()).collect();
    hands.sort();
    hands.dedup();
    let mut grasps: Vec<GraspType> = cells.iter().map(|c| c.1).collect();
    grasps.sort_by_key(|g| g.id());
    grasps.dedup();
    let (cw, ch) = CELL;
    let (gap, head, label) = (4, 22, 16);
    let width = grasps.len() * (cw + gap) + gap;
    let height = head + hands.len() * (label + 2 * (ch + gap)) + 18;
    let mut img = RgbImage::filled(width, height, [255, 255, 255]);
    let ink = [30, 30, 40];
    for (j, g) in grasps.iter().enumerate() {
        let text = format!("{} {}", g.id(), g.label());
        let x = gap + j * (cw + gap) + cw.saturating_sub(text_width(&text, 1)) / 2;
        draw_text(&mut img, &text, x, 7, 1, ink);
    }
    for (i, h) in hands.iter().enumerate() {
        let y0 = head + i * (label + 2 * (ch + gap));
        draw_text(&mut img, h, gap, y0 + 4, 1, ink);
        for (j, g) in grasps.iter().enumerate() {
            let x = gap + j * (cw + gap);
            match cells.iter().find(|c| &c.0 == h && c.1 == *g) {
                Some((_, _, exec, cmp)) => {
                    img.blit(exec, x, y0 + label);
                    img.blit(cmp, x, y0 + label + ch + gap);
                }
                None => draw_text(&mut img, "NO TRIAL", x + 60, y0 + label + 70, 1, ink),
            }
        }
    }
    // Legend.
    let y = height - 14;
    draw_text(&mut img, "CONTACTS AND VFS:", gap, y, 1, ink);
    let x = gap + text_width("CONTACTS AND VFS: ", 1);
    draw_text(&mut img, "ROBOT", x, y, 1, rgb(ROBOT));
    let x = x + text_width("ROBOT ", 1);
    draw_text(&mut img, "HUMAN", x, y, 1, rgb(HUMAN));
    let x = x + text_width("HUMAN   ", 1);
    draw_text(
        &mut img,
        "EXECUTION ROWS: END OF CLOSING, RED = CONTACT FORCE (5 MM/N)",
        x,
        y,
        1,
        ink,
    );
    Ok(img)
}
