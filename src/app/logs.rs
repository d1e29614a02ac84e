//! Commands on trial logs: `inspect`, `replay`, `export`.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

fn check_trial_id(log: &crate::replay::TrialLog, want: Option<&str>) -> Result<()> {
    let Some(want) = want else { return Ok(()) };
    let plan: serde_json::Value =
        serde_json::from_str(&log.metadata["trial_plan"]).unwrap_or_default();
    let id = plan["id"].as_str().unwrap_or_default();
    if id == want || plan["index"].as_u64().map(|i| i.to_string()).as_deref() == Some(want) {
        Ok(())
    } else {
        Err(Error::Usage(format!(
            "{}: holds trial '{id}', not '{want}'",
            log.path.display()
        )))
    }
}

/// `inspect LOG...`.
pub(super) fn inspect(logs: &[PathBuf]) -> Result<i32> {
    for l in logs {
        print!("{}", crate::replay::inspect(&crate::replay::read_log(l)?));
    }
    Ok(0)
}

/// `replay LOG [--verify] [--out NEW] [what-ifs]`: exit 1 when --verify finds a divergence.
pub(super) fn replay(hands_dir: &Path, a: &crate::cli::ReplayArgs) -> Result<i32> {
    let logged = crate::replay::read_log(&a.log)?;
    check_trial_id(&logged, a.trial.as_deref())?;
    let out = a.out.as_deref();
    if let Some(o) = out {
        crate::error::refuse_input_as_output("--out", o, &a.log, "the log being replayed")?;
    }
    let mut changes = crate::replay::Changes {
        hand: a.hand.clone(),
        hands_dir: Some(hands_dir.to_path_buf()),
        ..Default::default()
    };
    if let Some(e) = &a.object_error {
        changes.object_error = Some(crate::execute::ObjectError::parse(e).map_err(Error::Usage)?);
    }
    changes.params = super::param_flags(&a.params)?;
    let r = crate::replay::replay(&logged, &changes)?;
    for n in &r.version_notes {
        println!("note: {n} (a difference may come from the version change)");
    }
    if let Some(o) = out {
        crate::error::write_atomic(o, &r.bytes)?;
        println!("wrote {}", o.display());
    }
    if !a.verify {
        print!("{}", crate::replay::inspect(&r.log));
        return Ok(0);
    }
    match crate::replay::compare_logs(&logged, &r.log) {
        None => {
            println!(
                "verify: {} messages on {} channels bit-identical",
                logged.messages.len(),
                crate::log::CHANNELS.len()
            );
            Ok(0)
        }
        Some(d) => {
            println!("verify: FAILED at t = {:.4} s, channel {} message {}, field {}: logged {} vs replayed {}", d.t, d.topic, d.sequence, d.field, d.logged, d.replayed);
            Ok(1)
        }
    }
}

/// `export LOG --what joints|contacts --format csv|json`.
pub(super) fn export(log: &Path, trial: Option<&str>, what: &str, format: &str) -> Result<i32> {
    let logged = crate::replay::read_log(log)?;
    check_trial_id(&logged, trial)?;
    print!("{}", crate::replay::export(&logged, what, format)?);
    Ok(0)
}

fn parse_size(s: &str) -> Result<(usize, usize)> {
    let bad = || {
        Error::Usage(format!(
            "--size '{s}': expected WIDTHxHEIGHT in px, each 16..=4096"
        ))
    };
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (usize, usize) = (
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    );
    if !(16..=4096).contains(&w) || !(16..=4096).contains(&h) {
        return Err(bad());
    }
    Ok((w, h))
}

fn parse_view(s: &str) -> Result<(f32, f32)> {
    let bad = || {
        Error::Usage(format!(
            "--view '{s}': expected AZIMUTH,ELEVATION in degrees, elevation in [-89, 89]"
        ))
    };
    let (a, e) = s.split_once(',').ok_or_else(bad)?;
    let (a, e): (f32, f32) = (
        a.trim().parse().map_err(|_| bad())?,
        e.trim().parse().map_err(|_| bad())?,
    );
    if !a.is_finite() || !e.is_finite() || e.abs() > 89.0 {
        return Err(bad());
    }
    Ok((a, e))
}

/// `render LOG --frames ... --out PNG`.
pub(super) fn render(
    log: &Path,
    frames: &str,
    size: &str,
    (comparison, vfs): (bool, bool),
    view: Option<&str>,
    out: &Path,
) -> Result<i32> {
    let (w, h) = parse_size(size)?;
    let view = view.map(parse_view).transpose()?;
    crate::error::refuse_input_as_output("--out", out, log, "the log being drawn")?;
    let mut t = crate::render::LoggedTrial::from_log(&crate::log::read::read_log(log)?)?;
    if let Some((az, el)) = view {
        t.set_view(az, el);
    }
    t.show_vfs(vfs);
    let have = t.key_frames();
    let names: Vec<String> = have.iter().map(|k| k.name.clone()).collect();
    let mut chosen = Vec::new();
    for f in frames.split(',').map(str::trim).filter(|f| !f.is_empty()) {
        if f == "all" {
            chosen.extend(have.iter().cloned());
            continue;
        }
        match have.iter().find(|k| k.name == f) {
            Some(k) => chosen.push(k.clone()),
            None => {
                return Err(Error::Usage(format!(
                    "{}: trial {} has no key frame '{f}'; it has: {}",
                    log.display(),
                    t.id,
                    names.join(", ")
                )))
            }
        }
    }
    if chosen.is_empty() && !comparison {
        return Err(Error::Usage("--frames names no key frame".into()));
    }
    let img = match (chosen.is_empty(), comparison) {
        (true, _) => t.comparison(w, h),
        (false, false) => crate::render::strip(&t, &chosen, w, h),
        (false, true) => crate::render::strip_with_comparison(&t, &chosen, w, h),
    };
    crate::error::write_atomic(out, &img.png())?;
    let shown: Vec<String> = chosen
        .iter()
        .map(|k| format!("{} (t = {:.3} s)", k.name, k.t))
        .collect();
    println!(
        "wrote {} ({}x{} px): {}{}",
        out.display(),
        img.width,
        img.height,
        shown.join(", "),
        if comparison {
            " + contact comparison"
        } else {
            ""
        }
    );
    Ok(0)
}

/// `reference SCENE --out PNG [--view AZ,EL]... [--size WxH] [--param K=V]...`.
pub(super) fn reference(
    hands_dir: &Path,
    scene: &Path,
    views: &[String],
    size: &str,
    params: &[String],
    out: &Path,
) -> Result<i32> {
    let (w, h) = parse_size(size)?;
    let views = views
        .iter()
        .map(|v| parse_view(v).map(|(az, el)| crate::render::trial::view_from(az, el)))
        .collect::<Result<Vec<_>>>()?;
    let params = super::params_from_flags(params)?;
    params.validate().map_err(Error::Usage)?;
    let human_dir = hands_dir.join(crate::model::models::HUMAN);
    let mut models = crate::model::Models::from_dirs(&[], &human_dir)?;
    let name = models.add_scene(scene)?;
    // Never over an input: the scene, its models, the human hand's files.
    crate::error::refuse_input_as_output("--out", out, scene, "the scene")?;
    for input in models.input_files() {
        crate::error::refuse_input_as_output("--out", out, input, "an input file")?;
    }
    let sc = models.scene(&name)?;
    let r = crate::render::ReferencePicture::make(&models.human, sc, &params.sim)?;
    let img = r.strip(&views, w, h);
    crate::error::write_atomic(out, &img.png())?;
    println!(
        "wrote {} ({}x{} px): the human reference of scene '{name}' (grasp {}) at the end of closing",
        out.display(),
        img.width,
        img.height,
        sc.grasp
    );
    for c in r.contacts.iter().filter(|c| c.force_n > 0.0) {
        println!("  {c}");
    }
    Ok(0)
}

/// `figure DIR [--out PNG]`.
pub(super) fn figure(dir: &Path, out: Option<&Path>) -> Result<i32> {
    let out = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| dir.join("fig2.png"));
    let logs = crate::render::figure::perfect_data_logs(dir)?;
    // Never over a log it reads.
    for (log, _) in &logs {
        crate::error::refuse_input_as_output("--out", &out, log, "a log the figure is drawn from")?;
    }
    if logs.is_empty() {
        return Err(Error::Usage(format!(
            "{}: no perfect-data trial logs (condition 'none') in logs/; run the sweep with logs",
            dir.display()
        )));
    }
    let img = crate::render::figure::figure_of(&logs)?;
    crate::error::write_atomic(&out, &img.png())?;
    println!("wrote {} ({}x{} px)", out.display(), img.width, img.height);
    Ok(0)
}
