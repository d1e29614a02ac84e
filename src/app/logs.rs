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
        crate::error::refuse_input_as_output(o, &a.log, "the log being replayed")?;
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
