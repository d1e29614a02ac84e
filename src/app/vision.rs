//! The vision commands: `vision build-db|render|eval`, `classify`, `pipeline`.

use crate::cli::VisionCmd;
use crate::error::{Error, Result};
use crate::model::Models;
use std::path::Path;

/// The human hand and every scene of `scenes_dir` (the reference postures come from them).
fn human_and_scenes(hands_dir: &Path, scenes_dir: &Path) -> Result<Models> {
    let mut m = Models::with_human(hands_dir, &[])?;
    for p in super::models::files_in(scenes_dir, "json") {
        m.add_scene(&p)?;
    }
    Ok(m)
}

fn print_classification(
    d: &crate::vision::db::Database,
    c: &crate::vision::dataset::Classification,
) {
    let g = crate::GraspType::try_from(c.grasp)
        .map(|g| g.to_string())
        .unwrap_or_default();
    let q = crate::math::Quat::from_xyzw(
        c.orientation[0],
        c.orientation[1],
        c.orientation[2],
        c.orientation[3],
    );
    let rpy = crate::math::rpy_of(q);
    println!("grasp {g} (confidence {:.0} %), camera-to-hand orientation q = [{:.3}, {:.3}, {:.3}, {:.3}] (rpy [{:.1}, {:.1}, {:.1}] deg)", c.confidence * 100.0, c.orientation[0], c.orientation[1], c.orientation[2], c.orientation[3], rpy[0].to_degrees(), rpy[1].to_degrees(), rpy[2].to_degrees());
    if c.confidence < 0.5 {
        println!(
            "  low confidence: under half of the {} nearest samples vote for it (chance is 1 in 6); treat the grasp as uncertain",
            c.neighbours.len()
        );
    }
    for n in &c.neighbours {
        println!(
            "  neighbour {:>6}: grasp {:>2}, distance {:.4}",
            n.index, d.classes[n.index], n.distance
        );
    }
}

/// `vision ACTION`.
pub(super) fn vision(hands_dir: &Path, action: &VisionCmd) -> Result<i32> {
    match action {
        VisionCmd::BuildDb {
            per_grasp,
            size,
            cell,
            bins,
            seed,
            out,
            scenes_dir,
        } => build_db(
            hands_dir, *per_grasp, *size, *cell, *bins, *seed, out, scenes_dir,
        ),
        VisionCmd::Render {
            grasp,
            n,
            size,
            seed,
            out,
            scenes_dir,
        } => render(hands_dir, grasp, *n, *size, *seed, out, scenes_dir),
        VisionCmd::Eval {
            db,
            per_grasp,
            k,
            ann,
            scenes_dir,
        } => eval(hands_dir, db, *per_grasp, *k, *ann, scenes_dir),
    }
}

#[allow(clippy::too_many_arguments)]
fn build_db(
    hands_dir: &Path,
    per_grasp: usize,
    size: usize,
    cell: usize,
    bins: usize,
    seed: u64,
    out: &Path,
    scenes_dir: &Path,
) -> Result<i32> {
    if size < cell || cell == 0 || bins == 0 || per_grasp == 0 {
        return Err(Error::Usage(
            "need per-grasp >= 1, cell >= 1, bins >= 1 and size >= cell".into(),
        ));
    }
    let models = human_and_scenes(hands_dir, scenes_dir)?;
    crate::error::refuse_output_among_inputs("--out", out, models.input_files(), &[hands_dir])?;
    let postures = crate::vision::dataset::postures(&models)?;
    let human = &models.human;
    let hogp = crate::vision::hog::HogParams {
        cell,
        bins,
        signed: false,
    };
    let t0 = std::time::Instant::now();
    let db = crate::vision::dataset::build(human, &postures, per_grasp, size, &hogp, seed);
    let dt = t0.elapsed().as_secs_f64();
    if let Some(p) = out.parent() {
        std::fs::create_dir_all(p).map_err(|e| Error::Io {
            path: p.to_path_buf(),
            err: e,
        })?;
    }
    crate::error::write_atomic(out, &db.to_bytes())?;
    println!("vision db: {} samples ({} per grasp, {}x{} px, {} features) in {:.1} s = {:.0} images/s -> {}", db.classes.len(), per_grasp, size, size, db.dim, dt, db.classes.len() as f64 / dt, out.display());
    Ok(0)
}

fn render(
    hands_dir: &Path,
    grasp: &str,
    n: usize,
    size: usize,
    seed: u64,
    out: &Path,
    scenes_dir: &Path,
) -> Result<i32> {
    let g = crate::GraspType::parse(grasp).ok_or_else(|| {
        Error::Usage(format!(
            "unknown grasp '{grasp}' (known: 1, 2, 4, 9, 10, 12 or their names)"
        ))
    })?;
    let models = human_and_scenes(hands_dir, scenes_dir)?;
    crate::error::refuse_output_among_inputs("--out", out, models.input_files(), &[hands_dir])?;
    let postures = crate::vision::dataset::postures(&models)?;
    let human = &models.human;
    let posture = &postures
        .iter()
        .find(|(x, _)| *x == g)
        .expect("every grasp has a posture")
        .1;
    let var = crate::vision::dataset::Variation {
        posture_rad: 0.05,
        scale: (0.9, 1.1),
        noise: 0.0,
        blur: false,
    };
    std::fs::create_dir_all(out).map_err(|e| Error::Io {
        path: out.to_path_buf(),
        err: e,
    })?;
    let imgs: Vec<_> = (0..n)
        .map(|i| {
            crate::vision::dataset::sample(human, posture, size, &var, seed.wrapping_add(i as u64))
                .0
        })
        .collect();
    for (i, img) in imgs.iter().enumerate() {
        crate::vision::io::write_sheet(
            &out.join(format!("grasp{}_{i:03}.png", g.id())),
            std::slice::from_ref(img),
            1,
        )?;
    }
    crate::vision::io::write_sheet(&out.join("sheet.png"), &imgs, 4)?;
    println!(
        "wrote {} renders of grasp {g} and sheet.png to {}",
        imgs.len(),
        out.display()
    );
    Ok(0)
}

fn eval(
    hands_dir: &Path,
    db: &Path,
    per_grasp: usize,
    k: usize,
    ann: bool,
    scenes_dir: &Path,
) -> Result<i32> {
    if per_grasp == 0 || k == 0 {
        return Err(Error::Usage(format!(
            "vision eval: --per-grasp ({per_grasp}) and --k ({k}) must be >= 1"
        )));
    }
    let bytes = crate::vision::db::Database::read_bytes(db)?;
    let d = crate::vision::db::Database::from_bytes(&bytes, db)?;
    let db_hash = format!("{:016x}", crate::math::fnv1a(&[bytes.as_slice()]));
    if k > d.classes.len() {
        return Err(Error::Usage(format!(
            "vision eval: --k {k} exceeds the {} samples of {}",
            d.classes.len(),
            db.display()
        )));
    }
    let models = human_and_scenes(hands_dir, scenes_dir)?;
    let postures = crate::vision::dataset::postures(&models)?;
    let human = &models.human;
    let lsh = ann.then(|| crate::vision::knn::Lsh::build(&d.features, d.dim, 16, 8, 7));
    let mut e =
        crate::vision::dataset::evaluate(&d, lsh.as_ref(), human, &postures, per_grasp, k, 99);
    e.setup.database_fnv1a = db_hash;
    println!("vision eval: {} held-out renders, accuracy {:.1} % (chance 16.7 %), orientation error median {:.1} deg, p90 {:.1} deg ({} search, k = {k})", e.samples, e.accuracy * 100.0, e.median_orientation_error_deg, e.p90_orientation_error_deg, if ann { "LSH" } else { "exact" });
    println!("confusion (rows true, columns predicted; grasps 1 2 4 9 10 12):");
    for r in &e.confusion {
        println!(
            "  {}",
            r.iter().map(|v| format!("{v:>4}")).collect::<String>()
        );
    }
    // The approximate search writes beside, never over, the exact-search evaluation.
    let (json, svg) = if ann {
        ("eval-lsh.json", "confusion-lsh.svg")
    } else {
        ("eval.json", "confusion.svg")
    };
    let out = db.with_file_name(json);
    crate::error::write_atomic(&out, crate::error::to_json_pretty(&e, json)?.as_bytes())?;
    crate::error::write_atomic(
        &db.with_file_name(svg),
        crate::vision::dataset::confusion_svg(&e).as_bytes(),
    )?;
    println!("wrote {} and {svg}", out.display());
    Ok(0)
}

fn classify_image(
    image: &Path,
    db: &Path,
    k: usize,
    ann: bool,
) -> Result<(
    crate::vision::db::Database,
    crate::vision::dataset::Classification,
)> {
    let d = crate::vision::db::Database::load(db)?;
    let img = crate::vision::io::load_hand_image(image, d.width)?;
    let lsh = ann.then(|| crate::vision::knn::Lsh::build(&d.features, d.dim, 16, 8, 7));
    let c = crate::vision::dataset::classify(
        &d,
        lsh.as_ref(),
        &crate::vision::hog::hog(&img, &d.hog),
        k,
    )
    .ok_or_else(|| Error::Usage("classification failed (empty database?)".into()))?;
    Ok((d, c))
}

/// `classify IMAGE`.
pub(super) fn classify(image: &Path, db: &Path, k: usize, ann: bool) -> Result<i32> {
    let (d, c) = classify_image(image, db, k, ann)?;
    print_classification(&d, &c);
    Ok(0)
}

/// `pipeline`: image → grasp + orientation → the mapped robot trial → VF score against the
/// human reference of the scene as given.
pub(super) fn pipeline(
    hands_dir: &Path,
    image: &Path,
    scene: &Path,
    hand: &str,
    db: &Path,
    k: usize,
) -> Result<i32> {
    let (d, c) = classify_image(image, db, k, false)?;
    print_classification(&d, &c);
    let (mut models, name) = Models::with_hand(hands_dir, hand)?;
    let truth_scene = models.add_scene(scene)?;
    // The truth: the human reference of the scene as given.
    let params = crate::trial::Params::default();
    let truth = crate::trial::reference(&models, &truth_scene, &params)?;
    // The robot executes what was recognised, scored against that truth.
    let recognised = crate::vision::pipeline::recognised_scene(models.scene(&truth_scene)?, &c)?;
    let grasp = recognised.grasp;
    models.insert_scene(recognised);
    let spec = crate::execute::TrialSpec::single(
        &name,
        &truth_scene,
        crate::execute::ObjectError::NONE,
        0,
        true,
    );
    let r = Ok(std::sync::Arc::new(truth));
    let o = crate::trial::run_against(&models, &spec, &params, &r)?;
    if o.trial.is_none() {
        return Err(Error::Sim(o.describe().trim_end().to_string()));
    }
    println!("robot {name} executed the recognised grasp {grasp}:");
    print!("{}", o.describe());
    Ok(0)
}
