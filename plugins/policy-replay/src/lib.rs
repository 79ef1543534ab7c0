//! The `replay` policy backend: plays one recorded episode's action column back.
//!
//! Each call returns the next recorded action: call k after a trial's start (counted from the
//! first call, reset by [`Policy::reset`]) returns the frame `start + k * fps / rate_hz` of the
//! episode, `start` being the episode's first frame of the primitive `from_primitive` (the
//! hand-over: the expert's insertion primitive, whose first tick is the policy tree's first
//! `policy_insert` tick when both trees share approach and contact). So the replay follows the
//! recorded tick only if the executor calls it once per control tick from the `policy_insert`
//! hand-over on: a task with `policy.rate_hz: 1000` (the control rate), where the action of
//! tick k is used in tick k. With the `equivalent` column (a_eq, `collect --equivalent-for`),
//! the same seed and the dataset's policy tree, the replay sends the expert's commanded wrench
//! again; with `feed_forward` it sends the expert's F_ff under the policy's impedance.
//!
//! Past the episode's last frame a call fails the trial, or, with `hold_last: true`, returns the
//! last action again: contact is chaotic, so a replay lags its recording by a few ticks and may
//! still be short of the depth when the recording ends at the expert's success.
//!
//! The episode (or, with `episode: -1`, every episode, by seed) is read when the policy is
//! built; no file is read while the trial runs.

use std::collections::BTreeMap;
use std::path::Path;
use tacdiff_core::observation::PolicyInput;
use tacdiff_core::params::{Param, ParamSpec, Params};
use tacdiff_core::plugin::PluginError;
use tacdiff_core::policy::{Policy, PolicyFactory, PolicyOutput};
use tacdiff_recorder::{EpisodeFrames, read_episode, read_summary};

const DATASET: Param<str> =
    Param::path("dataset", None, "the LeRobot dataset folder (relative to the task file)");
const EPISODE: Param<i64> = Param::integer(
    "episode",
    -1,
    -1.0,
    9.007_199_254_740_992e15,
    "the episode to play; -1: the episode recorded from the trial's seed",
);
const ACTION: Param<str> = Param::text(
    "action",
    None,
    "the column: equivalent (action.equivalent, a_eq) or feed_forward (action, the expert's F_ff)",
);
const FROM_PRIMITIVE: Param<str> = Param::text(
    "from_primitive",
    Some("corner_insert"),
    "the first call plays the episode's first frame of this primitive (the expert's insertion)",
);
const RATE: Param<f64> = Param::scalar(
    "rate_hz",
    "Hz",
    1000.0,
    1.0,
    10000.0,
    "calls per second (the task's policy.rate_hz): a call advances fps / rate_hz frames",
);

const HOLD_LAST: Param<bool> = Param::flag(
    "hold_last",
    false,
    "after the episode's last frame, keep returning its last action (the expert's final push) \
     instead of failing the trial",
);

/// Parameters of the backend.
pub const PARAMS: &[ParamSpec] =
    &[DATASET.spec(), EPISODE.spec(), ACTION.spec(), FROM_PRIMITIVE.spec(), RATE.spec(), HOLD_LAST.spec()];

/// Which column to play.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ActionColumn {
    /// `action.equivalent`.
    Equivalent,
    /// `action`.
    FeedForward,
}

impl ActionColumn {
    /// From its name in the task file.
    pub fn parse(s: &str) -> Result<Self, PluginError> {
        match s {
            "equivalent" => Ok(Self::Equivalent),
            "feed_forward" => Ok(Self::FeedForward),
            other => Err(PluginError::failed(format!("action `{other}` (equivalent or feed_forward)"))),
        }
    }
}

/// The actions of one episode from its hand-over on.
#[derive(Clone, Debug)]
struct Track {
    episode: u64,
    actions: Vec<PolicyOutput>,
}

fn track(frames: &EpisodeFrames, column: ActionColumn, from: &str, dir: &Path) -> Result<Track, PluginError> {
    let e = frames.episode_index;
    let start = frames.primitive.iter().position(|p| p == from).ok_or_else(|| {
        PluginError::failed(format!("{}: episode {e} has no frame of primitive `{from}`", dir.display()))
    })?;
    let col = match column {
        ActionColumn::Equivalent => &frames.equivalent,
        ActionColumn::FeedForward => &frames.action,
    };
    if col.len() != frames.state.len() {
        return Err(PluginError::failed(format!(
            "{}: episode {e}: {} actions for {} frames",
            dir.display(),
            col.len(),
            frames.state.len()
        )));
    }
    Ok(Track { episode: e, actions: col[start..].to_vec() })
}

/// The replay policy.
#[derive(Clone, Debug)]
pub struct ReplayPolicy {
    /// Episodes by seed (`episode: -1`), or the one episode under key `None`.
    by_seed: BTreeMap<u64, Track>,
    fixed: Option<Track>,
    step: f64,
    /// The episode selected for the current trial, or why there is none.
    current: Result<Option<u64>, String>,
    calls: u64,
    /// Past the last frame, the last action again instead of an error.
    hold_last: bool,
}

impl ReplayPolicy {
    /// Reads the dataset's action column as `params` say.
    pub fn new(params: &Params) -> Result<Self, PluginError> {
        let mut p = params.clone();
        p.fill_defaults(PARAMS);
        let dir = Path::new(p.get(DATASET));
        if dir.as_os_str().is_empty() {
            return Err(PluginError::failed("`dataset` (a dataset folder) is required"));
        }
        let column = ActionColumn::parse(p.get(ACTION))?;
        let from = p.get(FROM_PRIMITIVE).to_string();
        let summary = read_summary(dir).map_err(PluginError::from_cause)?;
        if column == ActionColumn::Equivalent && summary.equivalent.is_none() {
            return Err(PluginError::failed(format!(
                "{}: action equivalent, but the dataset has no `action.equivalent` column \
                 (collect it with `tacdiff collect --equivalent-for TREE`)",
                dir.display()
            )));
        }
        let rate = p.get(RATE);
        let step = summary.fps as f64 / rate;
        let read = |e: u64| -> Result<Track, PluginError> {
            let f = read_episode(dir, e).map_err(PluginError::from_cause)?;
            track(&f, column, &from, dir)
        };
        let episode = p.get(EPISODE);
        let (mut by_seed, mut fixed) = (BTreeMap::new(), None);
        if episode >= 0 {
            fixed = Some(read(episode as u64)?);
        } else {
            for e in &summary.episodes {
                let seed = e.seed.ok_or_else(|| {
                    PluginError::failed(format!(
                        "{}: episode {} lists no seed; name the episode (`episode`)",
                        dir.display(),
                        e.episode_index
                    ))
                })?;
                by_seed.insert(seed, read(e.episode_index)?);
            }
        }
        Ok(Self { by_seed, fixed, step, current: Ok(None), calls: 0, hold_last: p.get(HOLD_LAST) })
    }

    fn selected(&self) -> Option<&Track> {
        match &self.current {
            Ok(Some(seed)) => self.by_seed.get(seed),
            _ => self.fixed.as_ref(),
        }
    }
}

impl Policy for ReplayPolicy {
    fn reset(&mut self, seed: u64) {
        self.calls = 0;
        self.current = if self.fixed.is_some() {
            Ok(None)
        } else if self.by_seed.contains_key(&seed) {
            Ok(Some(seed))
        } else {
            Err(format!("no episode of the dataset was recorded from seed {seed}"))
        };
    }

    fn act(&mut self, _input: &PolicyInput) -> Result<PolicyOutput, PluginError> {
        if let Err(m) = &self.current {
            return Err(PluginError::failed(m.clone()));
        }
        let track = self.selected().ok_or_else(|| PluginError::failed("no episode selected"))?;
        let mut k = (self.calls as f64 * self.step).round() as usize;
        if self.hold_last && k >= track.actions.len() {
            // The replayed trial lags the recorded one by a few ticks (contact is chaotic) and
            // may still be short of the depth when the recording ends at the expert's success.
            k = track.actions.len().saturating_sub(1);
        }
        let a = track.actions.get(k).copied().ok_or_else(|| {
            PluginError::failed(format!(
                "episode {} holds {} frames after the hand-over; call {} asked for frame {k}",
                track.episode,
                track.actions.len(),
                self.calls
            ))
        })?;
        self.calls += 1;
        Ok(a)
    }
}

/// The `replay` backend.
#[derive(Clone, Copy, Debug, Default)]
pub struct ReplayFactory;

impl PolicyFactory for ReplayFactory {
    fn name(&self) -> &str {
        "replay"
    }
    fn description(&self) -> &str {
        "plays one recorded episode's action column (equivalent or feed_forward) back, one action per call"
    }
    fn params(&self) -> &[ParamSpec] {
        PARAMS
    }
    fn create(&self, params: &Params) -> Result<Box<dyn Policy>, PluginError> {
        Ok(Box::new(ReplayPolicy::new(params)?))
    }
}
