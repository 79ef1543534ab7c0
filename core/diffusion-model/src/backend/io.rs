//! The checks every backend makes on what goes into the sampler and what comes out, with the
//! same wording in each.

use super::{BackendError, EngineError};
use crate::ModelConfig;
use tacdiff_core::policy::PolicyOutput;

/// Refuses an observation of another width than the network's input, or with a non-finite value.
pub fn check_observation<E: EngineError>(obs: &[f32], width: usize) -> Result<(), BackendError<E>> {
    if obs.len() != width {
        return Err(BackendError::Input(format!(
            "observation has {} values, the model takes {width}",
            obs.len()
        )));
    }
    match obs.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(BackendError::Input(format!("observation value {i} is {} (not finite)", obs[i]))),
        None => Ok(()),
    }
}

/// Refuses given noise of another length than one action consumes.
pub fn check_noise_len<E: EngineError>(noise: &[f32], len: usize) -> Result<(), BackendError<E>> {
    if noise.len() == len {
        Ok(())
    } else {
        Err(BackendError::Input(format!("noise has {} values, the sampler needs {len}", noise.len())))
    }
}

/// Refuses a model that is not a policy of the paper's shape: 36 inputs (18 x 2), 6 actions.
pub fn check_paper_shape<E: EngineError>(c: &ModelConfig) -> Result<(), BackendError<E>> {
    if c.input_width() == 36 && c.action_dim == 6 {
        Ok(())
    } else {
        Err(BackendError::Unsupported(format!(
            "input width {}, action width {}; the policy needs 36 -> 6",
            c.input_width(),
            c.action_dim
        )))
    }
}

/// The policy's action from the sampler's output: six values, all finite.
pub fn policy_action<E: EngineError>(y: &[f32]) -> Result<PolicyOutput, BackendError<E>> {
    let mut out = PolicyOutput::default();
    if y.len() != out.len() {
        return Err(BackendError::Unsupported(format!(
            "the sampler's output has {} values, the policy needs {}",
            y.len(),
            out.len()
        )));
    }
    out.copy_from_slice(y);
    check_finite(&out)?;
    Ok(out)
}

/// Refuses a non-finite action.
pub fn check_finite<E: EngineError>(y: &[f32]) -> Result<(), BackendError<E>> {
    if y.iter().all(|v| v.is_finite()) { Ok(()) } else { Err(BackendError::NonFinite(y.to_vec())) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::NoEngine;

    type R = Result<(), BackendError<NoEngine>>;

    fn text(r: R) -> String {
        r.err().map(|e| e.to_string()).unwrap_or_default()
    }

    #[test]
    fn widths_and_finiteness_are_checked_with_the_values_named() {
        assert!(check_observation::<NoEngine>(&[0.0; 36], 36).is_ok());
        assert_eq!(
            text(check_observation(&[0.0; 35], 36)),
            "invalid input: observation has 35 values, the model takes 36"
        );
        let mut obs = [0.0f32; 36];
        obs[4] = f32::INFINITY;
        assert_eq!(
            text(check_observation(&obs, 36)),
            "invalid input: observation value 4 is inf (not finite)"
        );
        assert_eq!(
            text(check_noise_len(&[0.0; 3], 4)),
            "invalid input: noise has 3 values, the sampler needs 4"
        );
        let y = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        assert_eq!(policy_action::<NoEngine>(&y).ok(), Some(y));
        assert!(matches!(policy_action::<NoEngine>(&y[..5]), Err(BackendError::Unsupported(_))));
        assert!(matches!(policy_action::<NoEngine>(&[f32::NAN; 6]), Err(BackendError::NonFinite(_))));
    }

    #[test]
    fn only_the_papers_shape_passes_the_policy_check() {
        let paper = ModelConfig::df(1).expect("df1");
        assert!(check_paper_shape::<NoEngine>(&paper).is_ok());
        let wide = ModelConfig { action_dim: 7, ..paper };
        assert_eq!(
            text(check_paper_shape(&wide)),
            "model unsupported by the policy: input width 36, action width 7; the policy needs 36 -> 6"
        );
    }
}
