// The paper's dynamic learning rate as a script (section 3, eq. (2)-(3)):
//   beta = 1 / (1 + e^(-theta * t)),  t = n - 2s,
// where n counts the FSM's reward errors and s the switches of their sign: the SMS's errors
// database, which the script reads as ctx.n and ctx.s (before this update's error). A run with
// this script gives the built-in `dynamic`'s trace, byte for byte, but for the trace's `policy`
// field.
//   learning_rate = { policy = "script", script = "policies/dynamic.rhai", params = { theta = 1.0 } }
// For a rule with a memory of its own, keep it in `this` (see surprise.rhai).

fn beta(ctx) {
    let theta = ctx.params.theta ?? 1.0;
    let t = ctx.n - 2.0 * ctx.s;
    1.0 / (1.0 + (-t * theta).exp())
}
