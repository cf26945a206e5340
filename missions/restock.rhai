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
    n += 1;
    for kind in kinds {
        rounds.push(named(sequence([
            navigate(from),
            retry(12, fallback([
                // One of this kind lies free: take it (the same one twice, then look again).
                sequence([
                    identify(#{ kind: kind }),
                    pick(#{ attempts: 2 }),
                ]),
                // All are buried: set aside one instrument lying on them, then look again.
                force_failure(sequence([
                    identify(#{ on_kind: kind, unknown: true }),
                    pick(#{ attempts: 2 }),
                    navigate("staging"),
                    place(),
                    navigate(from),
                ])),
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
