// The sample-average step size, a rule not built in: beta = 1 / (k + 1), where k is the
// entry's earlier updates, so each Q entry becomes the plain mean of the returns it has seen
// (Sutton & Barto 2018, Reinforcement Learning: An Introduction, 2nd ed., section 2.4, eq. 2.3).
// It is visit_count with omega = 1, written as a script; `floor` keeps beta from falling below
// a minimum, so an entry can still track a world that changes.
//   learning_rate = { policy = "script", script = "policies/sample_average.rhai", params = { floor = 0.0 } }

fn beta(ctx) {
    let floor = ctx.params.floor ?? 0.0;
    let beta = 1.0 / (ctx.visits + 1.0);
    if beta < floor { floor } else { beta }
}
