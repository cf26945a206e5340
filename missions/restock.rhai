// Restock: deliver one instrument of each requested kind to every destination of the ward.
// A Rhai mission: the loops below build the same kind of tree a YAML mission spells out.

let destinations = locations("destination");    // from the location library, in its order
let kinds = ["scissors", "forceps", "clamp"];
// The supply rooms share the work: instruments set aside while digging stay set aside.
let sources = locations("source");

let rounds = [];
let n = 0;
for to in destinations {
    let from = sources[n % sources.len()];
    let other = sources[(n + 1) % sources.len()];
    n += 1;
    for kind in kinds {
        rounds.push(named(sequence([
            // errand's library (missions/lib/take.yaml): its own supply room first, the other
            // when that one has none left to give.
            fallback([
                subtree("errand:take", #{ kind: kind, from: from }),
                subtree("errand:take", #{ kind: kind, from: other }),
            ]),
            navigate(to),
            deliver(#{ at: to, releases: 6 }),
        ]), `${kind} to ${to}`));
    }
}

mission("restock", #{ deliveries: rounds.len() }, sequence([
    log("restocking: {deliveries} deliveries"),
    sequence(rounds),
    dock(),
]))
