// Normalised surprise, a rule not built in: beta grows with how surprising this error is
// against the entry's recent errors,
//   beta = |delta| / (|delta| + m),   then   m <- (1 - rate) * m + rate * |delta|,
// where m (per entry, with scope = "entry"; per FSM by default) is a running mean of |delta|
// that starts at m0. A large error against calm history gives beta near 1; an error no larger
// than usual gives about 1/2; an exactly predicted outcome gives 0. After the normalised
// prediction-error learning rates of Pearce-Hall-style associability models (Pearce & Hall
// 1980) and of Behrens et al. (2007, Nat. Neurosci. 10:1214), simplified: one running mean.
//   learning_rate = { policy = "script", script = "policies/surprise.rhai", scope = "entry", params = { m0 = 1.0, rate = 0.1 } }

fn init() {
    #{ m: () }
}

fn beta(ctx) {
    if this.m == () {
        this.m = ctx.params.m0 ?? 1.0;
    }
    let rate = ctx.params.rate ?? 0.1;
    let surprise = ctx.delta.abs();
    let beta = if surprise == 0.0 { 0.0 } else { surprise / (surprise + this.m) };
    this.m = (1.0 - rate) * this.m + rate * surprise;
    beta
}
