//! `tacdiff dataset view`: one episode as a Rerun recording.

use super::rerun::{Scratch, Sink, convert, find_python};
use anyhow::Context;
use std::io::Write;
use std::path::{Path, PathBuf};
use tacdiff_recorder::read_episode;
use tacdiff_recorder::schema::OBSERVATION_NAMES;

const WRENCH: [&str; 6] = ["fx", "fy", "fz", "tx", "ty", "tz"];
const POSE: [&str; 6] = ["hole_x_m", "hole_y_m", "hole_z_m", "hole_rx_rad", "hole_ry_rad", "hole_rz_rad"];

/// The episode's frames as the converter's CSV (the `--trace` column names it has).
fn write_csv(path: &Path, f: &tacdiff_recorder::EpisodeFrames) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    let (eq, pose) = (!f.equivalent.is_empty(), !f.pose.is_empty());
    write!(w, "time_s")?;
    for n in OBSERVATION_NAMES {
        write!(w, ",{n}")?;
    }
    for c in WRENCH {
        write!(w, ",ff_{c}")?;
    }
    if eq {
        for c in WRENCH {
            write!(w, ",eq_{c}")?;
        }
    }
    if pose {
        write!(w, ",depth_m,{}", POSE.join(","))?;
    }
    writeln!(w, ",primitive,phase")?;
    for i in 0..f.time_s.len() {
        write!(w, "{}", f.time_s[i])?;
        for v in f.state[i].iter().chain(&f.action[i]) {
            write!(w, ",{v:e}")?;
        }
        if eq {
            for v in &f.equivalent[i] {
                write!(w, ",{v:e}")?;
            }
        }
        if pose {
            write!(w, ",{:e}", f.pose[i][2])?;
            for v in &f.pose[i] {
                write!(w, ",{v:e}")?;
            }
        }
        // Labels are tree node labels: no commas or newlines (the converter's CSV reader would
        // quote-parse them anyway).
        writeln!(w, ",{},{}", f.primitive[i].replace(',', ";"), f.phase[i].replace(',', ";"))?;
    }
    w.flush()
}

/// `tacdiff dataset view DIR --episode K [--rerun FILE.rrd | --rerun-connect ADDR]`.
pub fn view(dir: &Path, episode: u64, sink: &Sink) -> anyhow::Result<std::process::ExitCode> {
    if let Sink::File(p) = sink {
        super::outputs::check_file(p, "--rerun")?;
    }
    let python = find_python()?;
    let frames = read_episode(dir, episode)?;
    if frames.time_s.is_empty() {
        return Err(anyhow::anyhow!("{}: episode {episode} has no frames", dir.display()));
    }
    let scratch = Scratch::new(&format!("episode-{episode}"))?;
    let csv: PathBuf = scratch.0.join("episode.csv");
    write_csv(&csv, &frames).with_context(|| csv.display().to_string())?;
    let name =
        dir.file_name().map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into_owned());
    let outcome = if frames.success { "success" } else { "failure" };
    let seed = frames.seed.map_or_else(|| "-".to_string(), |s| s.to_string());
    let meta = serde_json::json!({
        "recording_id": format!("{name}-episode-{episode}-{}", super::rerun::run_stamp()),
        "name": format!("{name}, episode {episode}"),
        "summary": format!(
            "# {name}, episode {episode}\n\nDataset {}; seed {seed}; {outcome}; {} frames.\n",
            dir.display(),
            frames.time_s.len()
        ),
    });
    let line = convert(&python, &csv, &meta, sink, &scratch)?;
    println!("recording {line}");
    Ok(std::process::ExitCode::SUCCESS)
}
