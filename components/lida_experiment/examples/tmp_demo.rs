use lida_experiment::*;
fn main() {
    let p = Protocol { world: "w".into(), trials: 10, steps_per_trial: 500, seeds: 5, first_seed: 1, sample_every: 50, gamma: None, epsilon: None };
    let names = [("dynamic",1.6),("handcoded",1.2),("constant_0.5",0.95),("constant_0.9",0.63),("constant_0.1",0.32),("random",0.23)];
    let conds: Vec<ConditionResult> = names.iter().map(|(n,k)| ConditionResult{ name: n.to_string(), runs: (1..=5).map(|s| {
        let sf = s as f64;
        RunRecord{ condition: n.to_string(), seed: s, trial_box_distance_m: (0..10).map(|_| k/10.0 + 0.01*sf).collect(), trial_box_displacement_m: vec![0.01;10],
        pusher_reward_curve: (0..100).map(|i| k*0.3*(1.0-(-(i as f64)/20.0).exp()) + 0.02*((sf*1.7+i as f64*0.3).sin())).collect(), pusher_reward_sum: 100.0*k+sf, steps_run: 5000, reward_updates: 1, broadcasts: 2}
    }).collect()}).collect();
    let s = write_outputs(std::path::Path::new("/tmp/lida_demo"), &p, &conds).unwrap();
    print!("{}", render_table(&s));
}
