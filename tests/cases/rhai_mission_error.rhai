// A Rhai mission that calls a node that does not exist.
let stops = ["or_1", "or_2"];
let steps = [];
for s in stops {
    steps.push(navigate(s));
    steps.push(teleport(s));
}
mission("rounds", sequence(steps))
