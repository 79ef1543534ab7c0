//! The libtorch module against the reference sampler, and a short training run.

use tacdiff_diffusion_model::noise::{fill_standard_normal, noise_rng};
use tacdiff_diffusion_model::{Model, ModelConfig, Schedule};
use tacdiff_policy_torch::{
    TorchNet, TorchPolicy, TrainConfig, TrainingSet, denoising_loss, load_into, model_from, train,
};
use tch::nn::VarStore;

fn observation(k: usize) -> Vec<f32> {
    (0..36).map(|i| ((i * 7 + k * 13) % 17) as f32 * 0.3 - 2.4).collect()
}

#[test]
fn trainable_parameters_equal_the_closed_form() {
    for n in [128usize, 256] {
        let vs = VarStore::new(tch::Device::Cpu);
        let _net = TorchNet::new(&vs.root(), &ModelConfig::with_hidden(n));
        let count: i64 = vs.trainable_variables().iter().map(|t| t.numel() as i64).sum();
        assert_eq!(count as usize, ModelConfig::released_parameter_formula(n), "N = {n}");
        // BatchNorm running statistics are variables too, but not trained.
        assert_eq!(vs.variables().len(), vs.trainable_variables().len() + 6);
    }
}

#[test]
fn same_noise_gives_the_reference_action() {
    let c = ModelConfig::with_hidden(128);
    let m = Model::random(&c, 7).expect("random model");
    let policy = TorchPolicy::from_model(&m, 0, 1).expect("torch policy");
    let s = Schedule::new(&c);
    let mut noise = vec![0.0; c.noise_len()];
    let mut worst = 0.0f32;
    for k in 0..5 {
        fill_standard_normal(&mut noise_rng(k), &mut noise);
        let obs = observation(k as usize);
        let want = m.sample(&s, &obs, &noise, None).expect("reference");
        let mut trace = Vec::new();
        let got = policy.act_with_noise(&obs, &noise, Some(&mut trace)).expect("torch");
        assert_eq!(trace.len(), c.calls());
        assert_eq!(trace.last(), Some(&got));
        for (a, b) in got.iter().zip(&want) {
            worst = worst.max((a - b).abs() / b.abs().max(1e-3));
        }
    }
    assert!(worst < 1e-4, "worst relative difference {worst}");
}

#[test]
fn weights_round_trip_through_the_store() {
    let c = ModelConfig::with_hidden(128);
    let m = Model::random(&c, 3).expect("random model");
    let vs = VarStore::new(tch::Device::Cpu);
    let _net = TorchNet::new(&vs.root(), &c);
    load_into(&vs, &m).expect("load");
    let back = model_from(&vs, &c, None).expect("read back");
    assert_eq!(back, m);
}

#[test]
fn bad_inputs_are_refused() {
    let c = ModelConfig::with_hidden(128);
    let m = Model::random(&c, 1).expect("random model");
    let mut p = TorchPolicy::from_model(&m, 0, 1).expect("torch policy");
    let mut obs = observation(0);
    obs[4] = f32::NAN;
    let e = p.act_slice(&obs).expect_err("NaN must be refused");
    assert!(e.to_string().contains("observation value 4"), "{e}");
    let e = p.act_slice(&obs[..30]).expect_err("short input must be refused");
    assert!(e.to_string().contains("30 values"), "{e}");
    let mut wide = c.clone();
    wide.obs_dim = 20;
    if let Ok(m) = Model::random(&wide, 1) {
        let e = TorchPolicy::from_model(&m, 0, 1).err().expect("40-wide model must be refused");
        assert!(e.to_string().contains("input width 40"), "{e}");
    }
    let e = TorchPolicy::load(std::path::Path::new("/nonexistent/model.safetensors"), 0, 1)
        .err()
        .expect("missing file");
    assert!(e.to_string().contains("/nonexistent/model"), "{e}");
}

/// Actions that depend on the observation: a wrench that opposes the external force, plus a
/// little noise, so that a network that reads its input can beat one that does not.
fn synthetic_set(n: usize, seed: u64) -> TrainingSet {
    let mut rng = noise_rng(seed);
    let mut set = TrainingSet::default();
    let mut z = vec![0.0f32; 36 + 6];
    for _ in 0..n {
        fill_standard_normal(&mut rng, &mut z);
        let x: Vec<f32> = z[..36].iter().map(|v| v * 3.0).collect();
        let a: Vec<f32> = (0..6).map(|j| -0.8 * x[j] + 0.3 * x[18 + j] + 2.0 + 0.05 * z[36 + j]).collect();
        set.inputs.extend_from_slice(&x);
        set.actions.extend_from_slice(&a);
    }
    set
}

#[test]
fn a_short_training_run_lowers_the_validation_loss() {
    let data = synthetic_set(6000, 1);
    let cfg = TrainConfig {
        model: ModelConfig::with_hidden(128),
        epochs: 20,
        batch: 256,
        lr: 1e-3,
        val_every: 5,
        threads: 1,
        ..TrainConfig::default()
    };
    let mut steps = 0;
    let out = train(&cfg, &data, |_| steps += 1, |_| {}).expect("training");
    assert_eq!(out.split, (4800, 1200));
    assert_eq!(out.history.len(), 20);
    assert_eq!(steps, 20 * 19);
    let vals: Vec<f64> = out.history.iter().filter_map(|r| r.val_loss).collect();
    assert_eq!(vals.len(), 4, "validation at epochs 5, 10, 15, 20");
    assert!(vals[3] < vals[0], "validation loss did not fall: {vals:?}");
    let first_train = out.history[0].train_loss;
    let last_train = out.history[19].train_loss;
    assert!(last_train < 0.5 * first_train, "train loss {first_train} -> {last_train}");
    // Learning rate follows the cosine from 1e-3 down.
    assert!((out.history[0].lr - 1e-3).abs() < 1e-12 && out.history[19].lr < 1e-5);
    // On fresh data the trained net beats an untrained one by far.
    let held_out = synthetic_set(2000, 2);
    let trained = denoising_loss(&out.model, &held_out, 5).expect("loss");
    let untrained =
        denoising_loss(&Model::random(&cfg.model, 9).expect("random"), &held_out, 5).expect("loss");
    assert!(trained < 0.5 * untrained, "trained {trained}, untrained {untrained}");
    // And the trained weights sample the same action in libtorch as in the reference.
    let c = &out.model.config;
    let mut noise = vec![0.0; c.noise_len()];
    fill_standard_normal(&mut noise_rng(4), &mut noise);
    let obs = &held_out.inputs[..36];
    let want = out.model.sample(&Schedule::new(c), obs, &noise, None).expect("reference");
    let got = TorchPolicy::from_model(&out.model, 0, 1)
        .expect("policy")
        .act_with_noise(obs, &noise, None)
        .expect("act");
    for (a, b) in got.iter().zip(&want) {
        assert!((a - b).abs() <= 1e-4 * b.abs().max(1e-2), "{got:?} vs {want:?}");
    }
}

#[test]
fn normalised_training_stores_its_statistics() {
    let data = synthetic_set(1000, 3);
    let mut model = ModelConfig::with_hidden(128);
    model.normalise = true;
    let cfg =
        TrainConfig { model, epochs: 2, batch: 200, val_every: 1, threads: 1, ..TrainConfig::default() };
    let out = train(&cfg, &data, |_| {}, |_| {}).expect("training");
    let norm = out.model.norm.as_ref().expect("statistics");
    // The actions' mean is about 2 by construction.
    assert!(norm.action_mean.iter().all(|m| (m - 2.0).abs() < 0.5), "{:?}", norm.action_mean);
    assert!(norm.obs_std.iter().all(|s| *s > 1.0), "{:?}", norm.obs_std);
}

#[test]
fn training_refuses_bad_settings() {
    let data = synthetic_set(10, 4);
    let bad_lr = TrainConfig { lr: -1.0, ..TrainConfig::default() };
    assert!(train(&bad_lr, &data, |_| {}, |_| {}).is_err());
    let mut nan = data.clone();
    nan.actions[3] = f32::NAN;
    let cfg = TrainConfig { model: ModelConfig::with_hidden(128), ..TrainConfig::default() };
    let e = train(&cfg, &nan, |_| {}, |_| {}).expect_err("NaN in the data");
    assert!(e.to_string().contains("not finite"), "{e}");
}

#[test]
fn the_seeded_noise_stream_is_the_shared_one() {
    let c = ModelConfig::with_hidden(128);
    let m = Model::random(&c, 11).expect("random model");
    let mut p = TorchPolicy::from_model(&m, 5, 1).expect("torch policy");
    let obs = observation(2);
    let got = [p.act_slice(&obs).expect("act 1"), p.act_slice(&obs).expect("act 2")];
    let mut rng = noise_rng(5);
    let s = Schedule::new(&c);
    for g in &got {
        let mut noise = vec![0.0; c.noise_len()];
        fill_standard_normal(&mut rng, &mut noise);
        let want = m.sample(&s, &obs, &noise, None).expect("reference");
        for (a, b) in g.iter().zip(&want) {
            assert!((a - b).abs() <= 1e-4 * b.abs().max(1e-2), "{g:?} vs {want:?}");
        }
    }
    assert_ne!(got[0], got[1], "fresh noise for every action");
    p.reseed(5);
    assert_eq!(p.act_slice(&obs).expect("after reseed"), got[0]);
}

#[test]
fn a_clock_set_carries_the_time_since_the_hand_over_and_trains_a_clock_model() {
    // 12 ticks at 1 kHz, the first 4 before the hand-over (not kept), lag 2.
    let states: Vec<[f32; 18]> = (0..12).map(|k| [k as f32; 18]).collect();
    let actions: Vec<[f32; 6]> = (0..12).map(|k| [k as f32 * 0.5; 6]).collect();
    let keep: Vec<bool> = (0..12).map(|k| k >= 4).collect();
    let clock_layout = ModelConfig { clock: true, obs_dim: 19, ..ModelConfig::with_hidden(128) };
    let mut set = TrainingSet::new(&clock_layout);
    set.push_episode(&states, &[], &actions, &keep, 2, 1000.0).expect("rows");
    assert_eq!((set.len(), set.width()), (8, 38));
    let row = &set.inputs[..38];
    assert_eq!((row[0], row[18], row[19], row[37]), (4.0, 0.0, 2.0, -0.002));
    let last = &set.inputs[7 * 38..];
    assert_eq!((last[0], last[18], last[37]), (11.0, 0.007, 0.005));
    // An action that only the clock explains: a clock model learns it, and a paper model
    // is refused on these rows.
    let mut data = TrainingSet::new(&clock_layout);
    for e in 0..40 {
        let n = 150;
        let st: Vec<[f32; 18]> = (0..n).map(|k| [((e * 31 + k) % 7) as f32 * 0.1; 18]).collect();
        let ac: Vec<[f32; 6]> = (0..n).map(|k| [if k < 80 { 2.0 } else { -2.0 }; 6]).collect();
        data.push_episode(&st, &[], &ac, &vec![true; n], 6, 1000.0).expect("rows");
    }
    let mut model =
        ModelConfig { clock: true, obs_dim: 19, normalise: true, ..ModelConfig::with_hidden(128) };
    let cfg = |model: &ModelConfig| TrainConfig {
        model: model.clone(),
        epochs: 10,
        batch: 256,
        val_every: 5,
        threads: 1,
        ..TrainConfig::default()
    };
    let out = train(&cfg(&model), &data, |_| {}, |_| {}).expect("clock training");
    let vals: Vec<f64> = out.history.iter().filter_map(|r| r.val_loss).collect();
    assert!(vals[vals.len() - 1] < vals[0], "{vals:?}");
    model.clock = false;
    model.obs_dim = 18;
    let e = train(&cfg(&model), &data, |_| {}, |_| {}).expect_err("width mismatch");
    assert!(e.to_string().contains("clock"), "{e}");
}

#[test]
fn a_pose_set_without_the_internal_wrench_places_the_pose_and_needs_it() {
    let layout =
        ModelConfig { pose: true, internal_wrench: false, obs_dim: 18, ..ModelConfig::with_hidden(128) };
    let states: Vec<[f32; 18]> = (0..10).map(|k| std::array::from_fn(|i| (k * 100 + i) as f32)).collect();
    let poses: Vec<[f32; 6]> = (0..10).map(|k| [k as f32 * 1e-3; 6]).collect();
    let actions = vec![[1.0f32; 6]; 10];
    let mut set = TrainingSet::new(&layout);
    set.push_episode(&states, &poses, &actions, &[true; 10], 6, 1000.0).expect("rows");
    assert_eq!((set.len(), set.width()), (4, 36));
    let row = &set.inputs[..36];
    // f_ext of tick 6, then its twist (f_in, tau_in dropped), then its pose; then tick 0's.
    assert_eq!((row[0], row[5], row[6], row[11]), (600.0, 605.0, 612.0, 617.0));
    assert_eq!((row[12], row[17]), (0.006, 0.006));
    assert_eq!((row[18], row[24], row[30]), (0.0, 12.0, 0.0));
    let e = TrainingSet::new(&layout).push_episode(&states, &[], &actions, &[true; 10], 6, 1000.0);
    assert!(e.expect_err("no poses").to_string().contains("pose"));
}

#[test]
fn training_from_a_model_starts_where_it_ended_and_keeps_its_statistics() {
    let data = synthetic_set(2000, 6);
    let mut model = ModelConfig::with_hidden(128);
    model.normalise = true;
    let cfg =
        TrainConfig { model, epochs: 6, batch: 200, val_every: 1, threads: 1, ..TrainConfig::default() };
    let first = train(&cfg, &data, |_| {}, |_| {}).expect("training");
    let first_loss = first.history.last().and_then(|r| r.val_loss).expect("validated");
    // Other data, other statistics: the fine-tuned model keeps those of its start.
    let shifted = {
        let mut d = synthetic_set(2000, 7);
        d.actions.iter_mut().for_each(|a| *a += 1.0);
        d
    };
    let again = TrainConfig { init: Some(first.model.clone()), epochs: 1, lr: 1e-4, ..cfg.clone() };
    let tuned = train(&again, &shifted, |_| {}, |_| {}).expect("fine-tuning");
    assert_eq!(tuned.model.norm, first.model.norm);
    // One epoch at a small rate from the trained weights is far better than one from scratch.
    let fresh =
        train(&TrainConfig { epochs: 1, lr: 1e-4, ..cfg.clone() }, &data, |_| {}, |_| {}).expect("fresh");
    let (tuned_loss, fresh_loss) =
        (tuned.history[0].val_loss.expect("validated"), fresh.history[0].val_loss.expect("validated"));
    assert!(
        tuned_loss < 0.7 * fresh_loss,
        "from the model {tuned_loss}, fresh {fresh_loss} (first run {first_loss})"
    );
    // A start of another width is refused.
    let wide =
        TrainConfig { model: ModelConfig { normalise: true, ..ModelConfig::with_hidden(256) }, ..again };
    let e = train(&wide, &data, |_| {}, |_| {}).expect_err("another width");
    assert!(e.to_string().contains("width 128"), "{e}");
}
