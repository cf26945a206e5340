// Restock: deliver one instrument of each requested kind to every destination.
// A Rhai mission: the loops below build the same kind of tree a YAML mission spells out.

let destinations = ["or_1", "or_2", "or_3"];
let kinds = ["scissors", "forceps", "clamp"];

let rounds = [];
for to in destinations {
    for kind in kinds {
        rounds.push(named(sequence([
            navigate("central_supply"),
            retry(3, sequence([
                identify(#{ kind: kind }),
                pick(#{ attempts: 2 }),
            ])),
            navigate(to),
            deliver(to),
        ]), `${kind} to ${to}`));
    }
}

mission("restock", #{ deliveries: rounds.len() }, sequence([
    log("restocking: {deliveries} deliveries"),
    sequence(rounds),
    dock(),
]))
