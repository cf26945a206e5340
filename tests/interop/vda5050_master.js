// A master control no one at errand wrote: vda-5050-lib's MasterController (npm, MIT), stock,
// in VDA 5050 2.0 mode, driving `errand vehicle` and `errand fleet-sim` (tests/interop.rs
// starts them and the broker). Prints one line per event it heard through the library's own
// callbacks, `OK <what>` for each step that went as the spec says, and ends with `DONE` or
// `FAIL <why>` (exit 1).
//
//   node vda5050_master.js mqtt://127.0.0.1:PORT
"use strict";
const { MasterController, BlockingType, Topic } = require("vda-5050-lib");

const broker = process.argv[2];
const mc = new MasterController(
    { interfaceName: "uagv", transport: { brokerUrl: broker }, vdaVersion: "2.0.0" },
    {},
);
const lib1 = { manufacturer: "errand", serialNumber: "lib1" };
let seq = 0;
const say = (...a) => console.log(...a);
const fail = (why) => { say("FAIL " + why); process.exit(1); };
const within = (ms, what, p) => Promise.race([
    p, new Promise((_, rej) => setTimeout(() => rej(new Error(`${what}: nothing within ${ms} ms`)), ms))]);

/** The latest state of each vehicle, as the library delivers it. */
const states = new Map();
const waiters = [];
function onState(state, agvId) {
    states.set(agvId.serialNumber, state);
    for (const w of waiters.slice()) {
        if (w.serial === agvId.serialNumber && w.pred(state)) {
            waiters.splice(waiters.indexOf(w), 1);
            w.resolve(state);
        }
    }
}
function stateWhere(serial, ms, what, pred) {
    const now = states.get(serial);
    if (now && pred(now)) return Promise.resolve(now);
    return within(ms, what, new Promise((resolve) => waiters.push({ serial, pred, resolve })));
}

/** Assigns an order; resolves with (error, byCancelation) when the library says it is processed. */
function assign(agv, order, seen = {}) {
    return new Promise((resolve, reject) => {
        mc.assignOrder(agv, order, {
            onOrderProcessed: (err, byCancelation, active, ctx) => {
                say(`EVENT orderProcessed ${order.orderId}/${order.orderUpdateId} error=${err ? err.errorType : "none"} cancel=${byCancelation} active=${active}`);
                resolve({ err, byCancelation, active, state: ctx.state });
            },
            onNodeTraversed: (node) => { say(`EVENT nodeTraversed ${order.orderId} ${node.nodeId}`); (seen.nodes ||= []).push(node.nodeId); },
            onActionStateChanged: (as, err) => {
                say(`EVENT action ${as.actionId} ${as.actionStatus}${as.resultDescription ? " " + as.resultDescription : ""}`);
                (seen.actions ||= {})[as.actionId] = as;
            },
        }).catch(reject);
    });
}

/** An instant action; resolves with its final state or error, through the library's callbacks. */
function instant(agv, type) {
    const actionId = `${type}-${++seq}`;
    return new Promise((resolve, reject) => {
        mc.initiateInstantActions(agv, {
            instantActions: [{ actionId, actionType: type, blockingType: BlockingType.None, actionParameters: [] }],
        }, {
            onActionStateChanged: (as) => {
                say(`EVENT instant ${actionId} ${as.actionStatus}`);
                if (as.actionStatus === "FINISHED" || as.actionStatus === "FAILED") resolve({ as });
            },
            onActionError: (error) => { say(`EVENT instantError ${actionId} ${error.errorType}`); resolve({ error }); },
        }).catch(reject);
    });
}

const node = (id, s, released, actions = []) => ({ nodeId: id, sequenceId: s, released, actions });
const edge = (a, b, s, released) => ({ edgeId: `${a}-${b}`, sequenceId: s, startNodeId: a, endNodeId: b, released, actions: [] });
const act = (id, type, params = []) => ({ actionId: id, actionType: type, blockingType: BlockingType.Hard, actionParameters: params });
const here = (state, id, s) => ({
    nodeId: id, sequenceId: s, released: true, actions: [],
    nodePosition: { x: state.agvPosition.x, y: state.agvPosition.y, mapId: state.agvPosition.mapId, allowedDeviationXY: 0.5 },
});

async function main() {
    await within(10000, "connecting", mc.start());
    await mc.subscribe(Topic.State, {}, onState);
    const sheets = new Map();
    await mc.subscribe(Topic.Factsheet, {}, (f, agvId) => sheets.set(agvId.serialNumber, f));
    // A state now (a vehicle publishes one on a change, or every 30 s).
    for (const serial of ["lib1", "sim1", "sim2"]) {
        instant({ manufacturer: "errand", serialNumber: serial }, "stateRequest");
    }
    await stateWhere("lib1", 20000, "lib1's first state", (s) => s.lastNodeId === "dock");
    say("OK connected: the library reads errand's 2.0 state");
    const t0 = Date.now();
    while (!sheets.has("lib1") && Date.now() - t0 < 10000) await new Promise((r) => setTimeout(r, 100));
    if (!sheets.has("lib1")) fail("no factsheet reached the library");
    const types = sheets.get("lib1").protocolFeatures.agvActions.map((a) => a.actionType);
    if (!types.includes("pick") || !types.includes("drop")) fail(`factsheet actions ${types}`);
    say("OK factsheet");

    // 1. Detect what lies on top at central_supply (dock → corridor_west → central_supply? no:
    //    three nodes: dock, central_supply with detect).
    let seen = {};
    let r = await within(120000, "o1", assign(lib1, {
        orderId: "o1", orderUpdateId: 0,
        nodes: [node("dock", 0, true), node("central_supply", 2, true, [act("look", "detectObject")])],
        edges: [edge("dock", "central_supply", 1, true)],
    }, seen));
    if (r.err) fail(`o1: ${JSON.stringify(r.err)}`);
    const said = seen.actions.look.resultDescription || "";
    const top = ((said.split("on top: ")[1] || "").split(";")[0] || "").split("#")[0];
    if (!top) fail(`detectObject said ${said}`);
    say(`OK detect: ${top}`);

    // 2. Pick it, through three nodes to the drop, the last two first as a horizon; the update
    //    releases them. Paused and resumed on the way.
    seen = {};
    const base = {
        orderId: "o2", orderUpdateId: 0,
        nodes: [node("central_supply", 10, true, [act("take", "pick", [{ key: "loadId", value: top }])]),
            node("exceptions", 12, false), node("sorting", 14, false, [act("put", "drop")])],
        edges: [edge("central_supply", "exceptions", 11, false), edge("exceptions", "sorting", 13, false)],
    };
    const o2 = assign(lib1, base, seen);
    await stateWhere("lib1", 240000, "take FINISHED", (s) => s.actionStates.some((a) => a.actionId === "take" && a.actionStatus === "FINISHED"));
    const carrying = states.get("lib1");
    if (!carrying.loads || carrying.loads.length !== 1) fail(`loads after the pick: ${JSON.stringify(carrying.loads)}`);
    say("OK pick: the load is listed");
    const r2 = await within(5000, "o2 base processed", o2);
    if (r2.err || !r2.active) fail(`o2 base: ${JSON.stringify(r2)}`);
    seen = {};
    const update = {
        orderId: "o2", orderUpdateId: 1,
        nodes: [node("central_supply", 10, true), node("exceptions", 12, true), node("sorting", 14, true, [act("put", "drop")])],
        edges: [edge("central_supply", "exceptions", 11, true), edge("exceptions", "sorting", 13, true)],
    };
    const o2u = assign(lib1, update, seen);
    await stateWhere("lib1", 60000, "driving", (s) => s.driving);
    const p = await within(10000, "startPause", instant(lib1, "startPause"));
    if (!p.as || p.as.actionStatus !== "FINISHED") fail(`startPause: ${JSON.stringify(p)}`);
    await stateWhere("lib1", 10000, "paused and standing", (s) => s.paused && !s.driving);
    say("OK pause");
    const q = await within(10000, "stopPause", instant(lib1, "stopPause"));
    if (!q.as || q.as.actionStatus !== "FINISHED") fail(`stopPause: ${JSON.stringify(q)}`);
    say("OK resume");
    const r3 = await within(240000, "o2 update", o2u);
    if (r3.err || r3.byCancelation || r3.active) fail(`o2 update: ${JSON.stringify(r3.err)}`);
    if (!seen.actions.put || seen.actions.put.actionStatus !== "FINISHED") fail(`put: ${JSON.stringify(seen.actions.put)}`);
    say("OK order update processed, dropped");

    // 3. Cancel mid-drive: the library sees the order processed by cancellation.
    const o3 = assign(lib1, {
        orderId: "o3", orderUpdateId: 0,
        nodes: [node("sorting", 20, true), node("dock", 22, true)],
        edges: [edge("sorting", "dock", 21, true)],
    });
    await stateWhere("lib1", 60000, "driving o3", (s) => s.orderId === "o3" && s.driving);
    const c = instant(lib1, "cancelOrder");
    const r4 = await within(20000, "o3 cancelled", o3);
    if (!r4.byCancelation || r4.state.driving) fail(`o3: cancel=${r4.byCancelation} driving=${r4.state.driving}`);
    await within(5000, "cancelOrder FINISHED", c);
    say("OK cancel");

    // 4. Three refused orders, each reported to the library's callback with its error.
    const standing = states.get("lib1");
    const refused = [
        { orderId: "bad1", orderUpdateId: 0, nodes: [here(standing, "h", 0), node("atlantis", 2, true)], edges: [edge("h", "atlantis", 1, true)] },
        { orderId: "bad2", orderUpdateId: 0, nodes: [node("staging", 0, true), node("dock", 2, true)], edges: [edge("staging", "dock", 1, true)] },
        { orderId: "bad3", orderUpdateId: 0, nodes: [here(standing, "h", 0), node("sorting", 2, true, [act("x", "selfDestruct")])], edges: [edge("h", "sorting", 1, true)] },
    ];
    for (const o of refused) {
        const rr = await within(10000, `${o.orderId} refused`, assign(lib1, o));
        if (!rr.err) fail(`${o.orderId} was not refused`);
        say(`OK refused ${o.orderId}: ${rr.err.errorType}`);
    }

    // 5. Two of three fleet-sim vehicles dispatched at once.
    const a = await stateWhere("sim1", 20000, "sim1", (s) => !!s.agvPosition);
    const b = await stateWhere("sim2", 20000, "sim2", (s) => !!s.agvPosition);
    const f1 = assign({ manufacturer: "errand", serialNumber: "sim1" }, {
        orderId: "f1", orderUpdateId: 0, nodes: [here(a, "s1", 0), node("central_supply", 2, true)], edges: [edge("s1", "central_supply", 1, true)] });
    const f2 = assign({ manufacturer: "errand", serialNumber: "sim2" }, {
        orderId: "f2", orderUpdateId: 0, nodes: [here(b, "s2", 0), node("staging", 2, true)], edges: [edge("s2", "staging", 1, true)] });
    const [g1, g2] = await within(240000, "the fleet's orders", Promise.all([f1, f2]));
    if (g1.err || g2.err) fail(`fleet: ${JSON.stringify([g1.err, g2.err])}`);
    say("OK fleet: two vehicles at once");
    await mc.stop();
    say("DONE");
    process.exit(0);
}

main().catch((e) => fail(e && e.stack ? e.stack.split("\n")[0] : String(e)));
