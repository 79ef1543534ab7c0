//! `tacdiff dataset plot` and `tacdiff dataset info`.

use super::collect::size_text;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use tacdiff_recorder::{plot_episode, read_summary};

/// `tacdiff dataset plot DIR --episode K [-o out.png]`.
pub fn plot(dir: &Path, episode: u64, out: Option<&Path>) -> anyhow::Result<ExitCode> {
    let png = out.map_or_else(|| PathBuf::from(format!("episode-{episode}.png")), Path::to_path_buf);
    super::outputs::check_file(&png, "-o")?;
    plot_episode(dir, episode, &png)?;
    println!("{}", png.display());
    Ok(ExitCode::SUCCESS)
}

/// `tacdiff dataset info DIR [--json] [--episodes]`.
pub fn info(dir: &Path, json: bool, list: bool) -> anyhow::Result<ExitCode> {
    let s = read_summary(dir)?;
    let n = s.episodes.len();
    let ok = s.successes();
    let rate = if n == 0 { 0.0 } else { ok as f64 / n as f64 };
    let features: Vec<String> = s.info["features"]
        .as_object()
        .map(|m| {
            m.iter()
                .map(|(k, v)| format!("{k} {} {}", v["dtype"].as_str().unwrap_or("?"), v["shape"]))
                .collect()
        })
        .unwrap_or_default();
    if json {
        let episodes: Vec<_> = s
            .episodes
            .iter()
            .map(|e| serde_json::json!({"episode_index": e.episode_index, "length": e.length, "success": e.success, "seed": e.seed, "reason": e.reason.as_deref().map(super::vocab::reason_from_text), "time_s": e.duration_s, "chunk_index": e.chunk_index, "file_index": e.file_index}))
            .collect();
        let v = serde_json::json!({
            "dir": s.dir,
            "codebase_version": s.codebase_version,
            "fps": s.fps,
            "robot_type": s.robot_type,
            "tasks": s.tasks,
            "episodes": n,
            "successes": ok,
            "success_rate": rate,
            "frames": s.total_frames,
            "data_files": s.data_files.len(),
            "bytes": s.bytes,
            "staged": s.staged,
            "features": s.info["features"],
            "episode_list": if list { serde_json::json!(episodes) } else { serde_json::Value::Null },
        });
        super::vocab::print(v)?;
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "dataset {} (LeRobot {}, {} fps, robot {})",
        s.dir.display(),
        s.codebase_version,
        s.fps,
        s.robot_type
    );
    println!("tasks: {}", s.tasks.join("; "));
    println!(
        "{n} episodes, {ok} succeeded ({:.1} %), {} frames ({:.1} s of robot time)",
        100.0 * rate,
        s.total_frames,
        s.total_frames as f64 / s.fps.max(1) as f64
    );
    println!("{} data files, {} on disk", s.data_files.len(), size_text(s.bytes));
    println!("features: {}", features.join(", "));
    if s.staged > 0 {
        println!(
            "note: {} finished episodes of an interrupted collection are staged; run `tacdiff collect` again to add them",
            s.staged
        );
    }
    if list {
        for e in &s.episodes {
            println!(
                "  episode {:>5}  seed {:>8}  {:<8} {:>6} frames  {}",
                e.episode_index,
                e.seed.map_or("-".to_string(), |x| x.to_string()),
                match e.success {
                    Some(true) => "success",
                    Some(false) => "failure",
                    None => "-",
                },
                e.length,
                e.reason.as_deref().unwrap_or("")
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
