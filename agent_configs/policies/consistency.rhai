// The built-in `consistency` as a script (the same β to the last bit; tools/lida/tests/policies.rs
// checks the traces): per entry (scope = "entry"), beta = |m| / a, beta0 before the entry's
// first error; then m <- lambda * m + delta, a <- lambda * a + |delta|.
//   learning_rate = { policy = "script", script = "policies/consistency.rhai", scope = "entry", params = { beta0 = 0.5, lambda = 0.9 } }

fn init() {
    #{ m: 0.0, a: 0.0 }
}

fn beta(ctx) {
    let beta0 = ctx.params.beta0 ?? 0.5;
    let lambda = ctx.params.lambda ?? 0.9;
    let beta = if this.a > 0.0 {
        let r = this.m.abs() / this.a;
        if r > 1.0 { 1.0 } else { r }
    } else {
        beta0
    };
    this.m = lambda * this.m + ctx.delta;
    this.a = lambda * this.a + ctx.delta.abs();
    beta
}
