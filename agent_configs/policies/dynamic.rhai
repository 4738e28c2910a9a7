// The paper's dynamic learning rate as a script (section 3, eq. (2)-(3)):
//   beta = 1 / (1 + e^(-theta * t)),  t = n - 2s,
// where n counts the FSM's reward errors and s the switches of their sign. `this` keeps the
// memory (one per FSM with the default scope), the way the built-in `dynamic` does: a run with
// this script gives the built-in's trace, byte for byte, but for the trace's `policy` field.
//   learning_rate = { policy = "script", script = "policies/dynamic.rhai", params = { theta = 1.0 } }

fn init() {
    #{ n: 0.0, s: 0.0, last: () }
}

fn beta(ctx) {
    let theta = ctx.params.theta ?? 1.0;
    let t = this.n - 2.0 * this.s;
    let rate = #{ beta: 1.0 / (1.0 + (-t * theta).exp()), n: this.n, s: this.s };
    // An error of exactly 0 is no error.
    if ctx.delta != 0.0 {
        let positive = ctx.delta > 0.0;
        if this.last != () && this.last != positive {
            this.s += 1.0;
        }
        this.n += 1.0;
        this.last = positive;
    }
    rate
}
