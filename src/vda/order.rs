//! The order book: what a vehicle holds of master control's order, and the specification's rules
//! for taking an order or an update of it (VDA 5050 2.1, §6.6 and its Figure 8), its progress
//! node by node, cancelling it, and the states and errors the `state` message reports.
//!
//! Pure bookkeeping against the ward: it neither drives nor publishes. The vehicle asks it what
//! to do next ([`Book::next`]) and tells it what happened.

use super::msg::{Action, Edge, Invalid, Node, Order, cut, limits};
use crate::world::Ward;

/// An action's state (§6.11).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Received, not started.
    Waiting,
    /// Being prepared.
    Initializing,
    /// Under way.
    Running,
    /// Held (not used by errand: a running pick is not paused with an instrument on the magnet).
    Paused,
    /// Done.
    Finished,
    /// Given up, with its reason.
    Failed,
}

impl Status {
    /// The specification's word.
    pub fn word(self) -> &'static str {
        match self {
            Status::Waiting => "WAITING",
            Status::Initializing => "INITIALIZING",
            Status::Running => "RUNNING",
            Status::Paused => "PAUSED",
            Status::Finished => "FINISHED",
            Status::Failed => "FAILED",
        }
    }

    /// Finished or failed.
    pub fn ended(self) -> bool {
        matches!(self, Status::Finished | Status::Failed)
    }
}

/// One action's state, as `state.actionStates` carries it.
#[derive(Debug, Clone)]
pub struct ActionState {
    /// The action as master control sent it.
    pub action: Action,
    /// Where it stands.
    pub status: Status,
    /// What came of it (what was picked, seen, why it failed).
    pub result: Option<String>,
    /// The node (its sequence id) it runs at; `None`: an instant action.
    pub node_seq: Option<u64>,
}

/// One entry of `state.errors`.
#[derive(Debug, Clone, PartialEq)]
pub struct VdaError {
    /// `validationError`, `orderError`, `orderUpdateError`, `noRouteError`, `noOrderToCancel`, ...
    pub kind: String,
    /// `WARNING` or `FATAL`.
    pub fatal: bool,
    /// In words.
    pub description: String,
    /// What it refers to: (`headerId`, "12"), (`nodeId`, "or_9"), ...
    pub references: Vec<(String, String)>,
}

impl VdaError {
    /// A warning of `kind`.
    pub fn warning(kind: &str, description: String, references: Vec<(String, String)>) -> Self {
        VdaError {
            kind: kind.into(),
            fatal: false,
            description,
            references,
        }
    }

    /// Within what a state carries of one error: the description and each reference's value
    /// cut to [`limits::TEXT_LEN`], at most [`limits::ERROR_REFERENCES`] references.
    fn bounded(mut self) -> Self {
        self.description = cut(&self.description, limits::TEXT_LEN);
        self.references.truncate(limits::ERROR_REFERENCES);
        for (k, v) in &mut self.references {
            *k = cut(k, limits::ENUM_LEN);
            *v = cut(v, limits::TEXT_LEN);
        }
        self
    }

    /// Whether it is about an instant action or an `instantActions` message.
    fn about_instant_actions(&self) -> bool {
        INSTANT_WARNINGS.contains(&self.kind.as_str())
            || (self.kind == "validationError"
                && self
                    .references
                    .iter()
                    .any(|(k, v)| k == "topic" && v.ends_with("instantActions")))
    }
}

/// A node of the order, placed in the ward.
#[derive(Debug, Clone)]
pub struct Stop {
    /// The node as sent.
    pub node: Node,
    /// Where it is, metres; theta `None`: any heading.
    pub at: (f64, f64, Option<f64>),
    /// The ward's location there, if the node is one (by id, or within its deviation range).
    pub place: Option<String>,
    /// How far from `at` counts as being there, metres.
    pub deviation_m: f64,
}

/// How close the vehicle must stand to a node given without `allowedDeviationXY`, metres: the
/// distance at which errand counts the robot as at a location.
pub const DEFAULT_DEVIATION_M: f64 = 0.5;

/// The largest |theta| the order schema allows (its bound of π, as it writes it: a hair above
/// `std::f64::consts::PI`, which is why the literal stays).
#[allow(clippy::approx_constant)]
pub const THETA_MAX: f64 = 3.14159265359;

/// What the vehicle is to do next.
#[derive(Debug, Clone, PartialEq)]
pub enum Next {
    /// Run the action with this index in [`Book::actions`] (at the last node reached).
    Act(usize),
    /// Drive the first edge left to the first node left.
    Drive,
    /// Nothing released is left: wait for an update, or the order is done.
    Idle,
}

/// Checks an action against what the vehicle can do; `Err`: why not.
pub type Capable<'a> = &'a dyn Fn(&Action, &Stop) -> Result<(), String>;

/// What the vehicle holds of its order.
#[derive(Debug, Clone, Default)]
pub struct Book {
    /// The order's id ("" before the first).
    pub order_id: String,
    /// Its update.
    pub order_update_id: u64,
    /// The nodes still to reach, base then horizon; the first is the next one.
    pub nodes: Vec<Stop>,
    /// The edges still to drive: `edges[i]` leads to `nodes[i]`.
    pub edges: Vec<Edge>,
    /// The last node reached ("" before the first order).
    pub last_node_id: String,
    /// Its sequence id.
    pub last_node_seq: u64,
    /// The order's actions and the instant actions, in the order received.
    pub actions: Vec<ActionState>,
    /// What `state.errors` reports.
    pub errors: Vec<VdaError>,
}

/// How many ended instant actions the state keeps.
pub const KEEP_INSTANT: usize = 64;

/// The kinds of error a new accepted order clears (§6.6.4: reported until an order is taken).
const ORDER_WARNINGS: [&str; 4] = [
    "validationError",
    "orderError",
    "orderUpdateError",
    "noRouteError",
];

/// The kinds of error about an instant action: reported until the next `instantActions`
/// message is read or an order is taken (they are warnings: each says what became of the last
/// message).
const INSTANT_WARNINGS: [&str; 2] = ["instantActionError", "noOrderToCancel"];

/// What became of an order message.
#[derive(Debug, Clone, PartialEq)]
pub enum Taken {
    /// A new order, now held.
    New,
    /// An update, stitched on.
    Update,
    /// The update already held, sent again: ignored.
    Same,
    /// Refused, with the error now in [`Book::errors`].
    Refused,
}

impl Book {
    /// Whether the vehicle still executes an order or waits for its update: nodes left, or an
    /// order action not ended (§6.6.2, Figure 8, step 3).
    pub fn busy(&self) -> bool {
        !self.nodes.is_empty()
            || self
                .actions
                .iter()
                .any(|a| a.node_seq.is_some() && !a.status.ended())
    }

    /// The decision point: the last released node, reached or not, as (id, sequence id).
    fn decision_point(&self) -> (String, u64) {
        self.nodes
            .iter()
            .rev()
            .find(|s| s.node.released)
            .map_or((self.last_node_id.clone(), self.last_node_seq), |s| {
                (s.node.node_id.clone(), s.node.sequence_id)
            })
    }

    /// Adds an error, bounded: its text cut ([`VdaError::bounded`]); the same kind and
    /// description again is one entry (with the newest references); beyond
    /// [`limits::STATE_ERRORS`] the oldest warning goes (a fatal error only when all are fatal).
    pub fn report(&mut self, e: VdaError) {
        let e = e.bounded();
        if let Some(old) = self
            .errors
            .iter_mut()
            .find(|o| o.kind == e.kind && o.description == e.description && o.fatal == e.fatal)
        {
            *old = e;
            return;
        }
        self.errors.push(e);
        while self.errors.len() > limits::STATE_ERRORS {
            let i = self.errors.iter().position(|e| !e.fatal).unwrap_or(0);
            self.errors.remove(i);
        }
    }

    /// Removes the warnings about instant actions: a new `instantActions` message is read.
    pub fn clear_instant_warnings(&mut self) {
        self.errors
            .retain(|e| e.fatal || !e.about_instant_actions());
    }

    /// Removes the errors of `kind`.
    pub fn clear(&mut self, kind: &str) {
        self.errors.retain(|e| e.kind != kind);
    }

    /// Takes an order message (already read): checked, placed in the ward, then taken as new,
    /// stitched on as an update, ignored as a repeat, or refused with the error the
    /// specification names. `here`: where the vehicle stands.
    pub fn take(&mut self, order: Order, here: [f64; 3], ward: &Ward, capable: Capable) -> Taken {
        let refs = |extra: Vec<(String, String)>| {
            // §7.1's references, spelled as a master control matches them.
            let mut r = vec![("headerId".to_string(), order.header_id.to_string())];
            r.push(("topic".into(), "order".into()));
            r.push(("orderId".into(), order.order_id.clone()));
            r.push(("orderUpdateId".into(), order.order_update_id.to_string()));
            r.extend(extra);
            r
        };
        if let Err(Invalid { why, references }) = shape(&order) {
            self.report(VdaError::warning("validationError", why, refs(references)));
            return Taken::Refused;
        }
        // A new order while one runs is refused before anything costly (placing the nodes,
        // building the actions' missions) is done.
        if order.order_id != self.order_id && self.busy() {
            let why = format!(
                "order `{}` is still running (nodes or actions left): cancel it (instant action cancelOrder) before sending order `{}`",
                self.order_id, order.order_id
            );
            self.report(VdaError::warning("orderError", why, refs(Vec::new())));
            return Taken::Refused;
        }
        let stops = match place_all(&order.nodes, ward) {
            Ok(stops) => stops,
            Err(Invalid { why, references }) => {
                self.report(VdaError::warning("validationError", why, refs(references)));
                return Taken::Refused;
            }
        };
        if let Err((why, references)) = can_do(&order, &stops, capable) {
            self.report(VdaError::warning("orderError", why, refs(references)));
            return Taken::Refused;
        }
        if let Some((why, node)) = route(&stops, ward) {
            self.report(VdaError::warning(
                "noRouteError",
                why,
                refs(vec![("nodeId".into(), node)]),
            ));
            return Taken::Refused;
        }
        let Some(first) = stops.first() else {
            return Taken::Refused;
        };
        if order.order_id != self.order_id {
            let d = (first.at.0 - here[0]).hypot(first.at.1 - here[1]);
            if d > first.deviation_m {
                let why = format!(
                    "the order's first node `{}` is {d:.2} m from where the vehicle stands ({:.2}, {:.2}); it must be within {:.2} m (allowedDeviationXY)",
                    first.node.node_id, here[0], here[1], first.deviation_m
                );
                self.report(VdaError::warning(
                    "orderError",
                    why,
                    refs(vec![("nodeId".into(), first.node.node_id.clone())]),
                ));
                return Taken::Refused;
            }
            self.errors.retain(|e| {
                !ORDER_WARNINGS.contains(&e.kind.as_str())
                    && e.kind != "actionFailed"
                    && !e.about_instant_actions()
            });
            // §6.10.6: action states are kept until a new order arrives; what still runs stays.
            self.actions.retain(|a| !a.status.ended());
            self.order_id = order.order_id.clone();
            self.order_update_id = order.order_update_id;
            self.edges = order.edges.clone();
            self.nodes = stops;
            self.add_actions_of_nodes(0);
            // The first node is where the vehicle stands: reached at once.
            self.arrive();
            return Taken::New;
        }
        if order.order_update_id < self.order_update_id {
            let why = format!(
                "order `{}` update {} is older than update {} the vehicle holds; it goes on with that one",
                order.order_id, order.order_update_id, self.order_update_id
            );
            self.report(VdaError::warning("orderUpdateError", why, refs(Vec::new())));
            return Taken::Refused;
        }
        if order.order_update_id == self.order_update_id {
            return Taken::Same;
        }
        // Stitching: the update's first node is the decision point (still to reach, or reached
        // when the base was done), by id and sequence id.
        let (id, seq) = self.decision_point();
        if first.node.node_id != id || first.node.sequence_id != seq {
            let why = format!(
                "order `{}` update {} starts at node `{}` (sequence {}), not at the end of the base the vehicle holds, `{id}` (sequence {seq})",
                order.order_id, order.order_update_id, first.node.node_id, first.node.sequence_id
            );
            self.report(VdaError::warning(
                "orderUpdateError",
                why,
                refs(vec![("nodeId".into(), first.node.node_id.clone())]),
            ));
            return Taken::Refused;
        }
        // The horizon is replaced; the stitching node keeps what the first message said of it.
        let keep = self.nodes.iter().take_while(|s| s.node.released).count();
        self.nodes.truncate(keep);
        self.edges.truncate(keep);
        let from = self.nodes.len();
        self.nodes.extend(stops.into_iter().skip(1));
        self.edges.extend(order.edges.iter().cloned());
        self.order_update_id = order.order_update_id;
        self.errors
            .retain(|e| !ORDER_WARNINGS.contains(&e.kind.as_str()));
        // Horizon actions announced before are dropped with the horizon; the new ones come in.
        let seqs: Vec<u64> = self.nodes.iter().map(|s| s.node.sequence_id).collect();
        self.actions.retain(|a| {
            a.node_seq
                .is_none_or(|s| s <= self.last_node_seq || seqs.contains(&s))
        });
        self.add_actions_of_nodes(from);
        Taken::Update
    }

    /// Adds an instant action's state, forgetting the oldest ended instant actions beyond
    /// [`KEEP_INSTANT`] (2.1 has no action to clear them, and the state must stay small).
    pub fn add_instant(&mut self, action: Action) -> usize {
        let ended = |a: &ActionState| a.node_seq.is_none() && a.status.ended();
        let mut extra = self
            .actions
            .iter()
            .filter(|a| ended(a))
            .count()
            .saturating_sub(KEEP_INSTANT - 1);
        self.actions.retain(|a| {
            if extra > 0 && ended(a) {
                extra -= 1;
                false
            } else {
                true
            }
        });
        self.actions.push(ActionState {
            action,
            status: Status::Running,
            result: None,
            node_seq: None,
        });
        self.actions.len() - 1
    }

    /// Adds the actions of `nodes[from..]` as WAITING.
    fn add_actions_of_nodes(&mut self, from: usize) {
        for stop in self.nodes.iter().skip(from) {
            for a in &stop.node.actions {
                if self
                    .actions
                    .iter()
                    .any(|s| s.action.action_id == a.action_id)
                {
                    continue;
                }
                self.actions.push(ActionState {
                    action: a.clone(),
                    status: Status::Waiting,
                    result: None,
                    node_seq: Some(stop.node.sequence_id),
                });
            }
        }
    }

    /// What to do next: an action waiting at the node reached, else the next released edge.
    pub fn next(&self) -> Next {
        if let Some(i) = self.actions.iter().position(|a| {
            a.node_seq == Some(self.last_node_seq) && !a.status.ended() && !self.order_id.is_empty()
        }) {
            return Next::Act(i);
        }
        match (self.nodes.first(), self.edges.first()) {
            (Some(n), Some(e)) if n.node.released && e.released => Next::Drive,
            _ => Next::Idle,
        }
    }

    /// The first node left is reached: it and the edge to it leave the lists, it is the last
    /// node.
    pub fn arrive(&mut self) {
        if self.nodes.is_empty() {
            return;
        }
        let stop = self.nodes.remove(0);
        // The edge that led here (none to an order's first node).
        if self
            .edges
            .first()
            .is_some_and(|e| e.sequence_id.checked_add(1) == Some(stop.node.sequence_id))
        {
            self.edges.remove(0);
        }
        self.last_node_id = stop.node.node_id;
        self.last_node_seq = stop.node.sequence_id;
    }

    /// Cancels the order (§6.6.3): every order action not ended is FAILED with `why`, the nodes
    /// and edges left are dropped; the order's ids are kept. `false`: there was nothing to
    /// cancel.
    pub fn cancel(&mut self, why: &str) -> bool {
        if !self.busy() {
            return false;
        }
        for a in &mut self.actions {
            if a.node_seq.is_some() && !a.status.ended() {
                a.status = Status::Failed;
                a.result = Some(why.to_string());
            }
        }
        self.nodes.clear();
        self.edges.clear();
        true
    }
}

/// The order's shape (§6.6): at least one node, one edge fewer, sequence ids alternating from
/// the first node's, each edge between its neighbours, the released part first, action ids
/// unique.
fn shape(order: &Order) -> Result<(), Invalid> {
    let invalid = |why: String| Invalid {
        why,
        references: Vec::new(),
    };
    let Some(first) = order.nodes.first() else {
        return Err(invalid("the order has no nodes".into()));
    };
    if order.edges.len() + 1 != order.nodes.len() {
        return Err(invalid(format!(
            "the order has {} nodes and {} edges; an order has one edge fewer than nodes",
            order.nodes.len(),
            order.edges.len()
        )));
    }
    if !first.released {
        return Err(invalid(format!(
            "the order's first node `{}` is not released",
            first.node_id
        )));
    }
    let s0 = first.sequence_id;
    let mut horizon = false;
    for (k, n) in order.nodes.iter().enumerate() {
        let Some(want) = s0.checked_add(2 * k as u64) else {
            return Err(invalid(format!(
                "node `{}`: the sequence ids run past the largest number",
                n.node_id
            )));
        };
        if n.sequence_id != want {
            return Err(invalid(format!(
                "node `{}` has sequenceId {}; after the first node's {s0} it must be {want} (nodes even, edges odd)",
                n.node_id, n.sequence_id
            )));
        }
        if horizon && n.released {
            return Err(invalid(format!(
                "node `{}` is released after a node that is not: the base comes before the horizon",
                n.node_id
            )));
        }
        horizon |= !n.released;
    }
    let mut horizon = false;
    for (k, (e, (a, b))) in order
        .edges
        .iter()
        .zip(order.nodes.iter().zip(order.nodes.iter().skip(1)))
        .enumerate()
    {
        let Some(want) = s0.checked_add(2 * k as u64 + 1) else {
            return Err(invalid(format!(
                "edge `{}`: the sequence ids run past the largest number",
                e.edge_id
            )));
        };
        if e.sequence_id != want {
            return Err(invalid(format!(
                "edge `{}` has sequenceId {}; between nodes {} and {} it must be {want}",
                e.edge_id, e.sequence_id, a.sequence_id, b.sequence_id
            )));
        }
        if e.start_node_id != a.node_id || e.end_node_id != b.node_id {
            return Err(invalid(format!(
                "edge `{}` goes from `{}` to `{}`, but it lies between nodes `{}` and `{}`",
                e.edge_id, e.start_node_id, e.end_node_id, a.node_id, b.node_id
            )));
        }
        if e.released && !b.released {
            return Err(invalid(format!(
                "edge `{}` is released but its end node `{}` is not",
                e.edge_id, b.node_id
            )));
        }
        if horizon && e.released {
            return Err(invalid(format!(
                "edge `{}` is released after an edge that is not",
                e.edge_id
            )));
        }
        horizon |= !e.released;
    }
    let mut ids: Vec<&str> = order
        .nodes
        .iter()
        .flat_map(|n| n.actions.iter())
        .chain(order.edges.iter().flat_map(|e| e.actions.iter()))
        .map(|a| a.action_id.as_str())
        .collect();
    ids.sort_unstable();
    if let Some(w) = ids.windows(2).find(|w| w.first() == w.get(1)) {
        return Err(invalid(format!(
            "action id `{}` is used twice in the order",
            w.first().copied().unwrap_or_default()
        )));
    }
    Ok(())
}

/// The ward's map id: its map file's stem (`maps/ward.yaml` → `ward`).
pub fn map_id(ward: &Ward) -> String {
    ward.map_path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Places every node in the ward: a location by its id, or its `nodePosition` on the ward's
/// map.
fn place_all(nodes: &[Node], ward: &Ward) -> Result<Vec<Stop>, Invalid> {
    let map = map_id(ward);
    nodes
        .iter()
        .map(|n| {
            let references = vec![("nodeId".to_string(), n.node_id.clone())];
            let invalid = |why: String| Invalid {
                why,
                references: references.clone(),
            };
            let deviation_m = n
                .node_position
                .as_ref()
                .and_then(|p| p.allowed_deviation_xy)
                .filter(|d| d.is_finite() && *d > 0.0)
                .unwrap_or(DEFAULT_DEVIATION_M);
            if let Some(p) = &n.node_position {
                if p.map_id != map {
                    return Err(invalid(format!(
                        "node `{}` is on map `{}`; this vehicle's ward has map `{map}`",
                        n.node_id, p.map_id
                    )));
                }
                if !(p.x.is_finite() && p.y.is_finite()) || p.theta.is_some_and(|t| !t.is_finite())
                {
                    return Err(invalid(format!(
                        "node `{}`'s position is not a finite number",
                        n.node_id
                    )));
                }
                if let Some(t) = p.theta.filter(|t| t.abs() > THETA_MAX) {
                    return Err(invalid(format!(
                        "node `{}`'s theta {t} is outside [-π, π] (the order schema's range, -3.14159265359 to 3.14159265359)",
                        n.node_id
                    )));
                }
                let place = ward
                    .location(&n.node_id)
                    .or_else(|| ward.location_near(p.x, p.y, deviation_m))
                    .map(|l| l.name.clone());
                return Ok(Stop {
                    node: n.clone(),
                    at: (p.x, p.y, p.theta),
                    place,
                    deviation_m,
                });
            }
            let Some(l) = ward.location(&n.node_id) else {
                let hint = crate::diag::did_you_mean(&n.node_id, ward.names())
                    .map(|s| format!(" (did you mean `{s}`?)"))
                    .unwrap_or_default();
                return Err(invalid(format!(
                    "node `{}` has no nodePosition and is no location of the ward{hint}",
                    n.node_id
                )));
            };
            Ok(Stop {
                node: n.clone(),
                at: (l.pose[0], l.pose[1], Some(l.pose[2])),
                place: Some(l.name.clone()),
                deviation_m,
            })
        })
        .collect()
}

/// What the vehicle cannot do of the order: trajectories, actions on edges, node actions it
/// does not have or cannot do where they are.
fn can_do(
    order: &Order,
    stops: &[Stop],
    capable: Capable,
) -> Result<(), (String, Vec<(String, String)>)> {
    for e in &order.edges {
        let r = vec![("edgeId".to_string(), e.edge_id.clone())];
        if e.trajectory.is_some() {
            return Err((
                format!(
                    "edge `{}` has a trajectory; errand plans its own path on the ward's map",
                    e.edge_id
                ),
                r,
            ));
        }
        if let Some(a) = e.actions.first() {
            return Err((
                format!(
                    "edge `{}` has action `{}`; errand runs actions on nodes only",
                    e.edge_id, a.action_type
                ),
                r,
            ));
        }
        if e.max_speed.is_some_and(|v| !(v.is_finite() && v > 0.0)) {
            return Err((
                format!("edge `{}`'s maxSpeed must be above 0", e.edge_id),
                r,
            ));
        }
    }
    for s in stops {
        for a in &s.node.actions {
            capable(a, s).map_err(|why| {
                (
                    why,
                    vec![
                        ("nodeId".to_string(), s.node.node_id.clone()),
                        ("actionId".to_string(), a.action_id.clone()),
                        ("actionType".to_string(), a.action_type.clone()),
                    ],
                )
            })?;
        }
    }
    Ok(())
}

/// Where the ward has no way to a node: off the free floor, or cut off from the rest.
fn route(stops: &[Stop], ward: &Ward) -> Option<(String, String)> {
    stops.iter().find_map(|s| {
        ward.problem_at(s.at.0, s.at.1).map(|why| {
            (
                format!("no route to node `{}`: {why}", s.node.node_id),
                s.node.node_id.clone(),
            )
        })
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::indexing_slicing, reason = "tests")]
    use super::*;
    use crate::vda::msg::BlockingType;

    fn ward() -> Ward {
        Ward::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("locations.yaml"))
            .unwrap()
    }

    fn node(id: &str, seq: u64, released: bool, actions: &[&str]) -> Node {
        Node {
            node_id: id.into(),
            sequence_id: seq,
            released,
            node_position: None,
            actions: actions
                .iter()
                .map(|a| Action {
                    action_type: "detectObject".into(),
                    action_id: (*a).into(),
                    action_description: None,
                    blocking_type: BlockingType::Hard,
                    action_parameters: None,
                })
                .collect(),
        }
    }

    fn order(id: &str, update: u64, nodes: Vec<Node>) -> Order {
        let edges = nodes
            .windows(2)
            .map(|w| Edge {
                edge_id: format!("{}-{}", w[0].node_id, w[1].node_id),
                sequence_id: w[0].sequence_id + 1,
                released: w[1].released,
                start_node_id: w[0].node_id.clone(),
                end_node_id: w[1].node_id.clone(),
                max_speed: None,
                trajectory: None,
                actions: Vec::new(),
            })
            .collect();
        Order {
            header_id: 1,
            order_id: id.into(),
            order_update_id: update,
            nodes,
            edges,
        }
    }

    const DOCK: [f64; 3] = [1.75, 2.75, std::f64::consts::FRAC_PI_2];
    fn any(_: &Action, _: &Stop) -> Result<(), String> {
        Ok(())
    }

    #[test]
    fn a_new_order_is_at_its_first_node_and_drives_only_what_is_released() {
        let w = ward();
        let mut b = Book::default();
        let o = order(
            "o",
            0,
            vec![
                node("dock", 0, true, &[]),
                node("or_1", 2, true, &["a"]),
                node("or_2", 4, false, &[]),
            ],
        );
        assert_eq!(b.take(o, DOCK, &w, &any), Taken::New);
        assert_eq!((b.last_node_id.as_str(), b.last_node_seq), ("dock", 0));
        assert_eq!(b.nodes.len(), 2);
        assert_eq!(b.edges.first().unwrap().sequence_id, 1);
        assert_eq!(b.next(), Next::Drive);
        b.arrive();
        assert_eq!(b.next(), Next::Act(0));
        b.actions[0].status = Status::Finished;
        // or_2 is the horizon: the vehicle waits at or_1.
        assert_eq!(b.next(), Next::Idle);
        assert!(b.busy(), "a horizon is left");
        // The same update again is ignored; an older one refused.
        let again = order(
            "o",
            0,
            vec![node("dock", 0, true, &[]), node("or_1", 2, true, &[])],
        );
        assert_eq!(b.take(again, DOCK, &w, &any), Taken::Same);
        // A new order while this one has a horizon is refused.
        let other = order("p", 0, vec![node("or_1", 0, true, &[])]);
        assert_eq!(b.take(other, DOCK, &w, &any), Taken::Refused);
        assert_eq!(b.errors.last().unwrap().kind, "orderError");
        // An update not starting at the decision point is refused; one that does is stitched.
        let wrong = order(
            "o",
            1,
            vec![node("dock", 0, true, &[]), node("or_2", 2, true, &[])],
        );
        assert_eq!(b.take(wrong, DOCK, &w, &any), Taken::Refused);
        assert_eq!(b.errors.last().unwrap().kind, "orderUpdateError");
        let up = order(
            "o",
            2,
            vec![
                node("or_1", 2, true, &["ignored"]),
                node("or_3", 4, true, &["b"]),
            ],
        );
        assert_eq!(b.take(up, DOCK, &w, &any), Taken::Update);
        assert!(b.errors.is_empty(), "{:?}", b.errors);
        assert_eq!(b.nodes.len(), 1);
        assert_eq!(b.nodes[0].node.node_id, "or_3");
        let ids: Vec<&str> = b
            .actions
            .iter()
            .map(|a| a.action.action_id.as_str())
            .collect();
        assert_eq!(
            ids,
            ["a", "b"],
            "the stitching node keeps its first actions"
        );
        let old = order(
            "o",
            1,
            vec![node("or_1", 2, true, &[]), node("or_2", 4, true, &[])],
        );
        assert_eq!(b.take(old, DOCK, &w, &any), Taken::Refused);
        assert_eq!(b.order_update_id, 2);
        assert_eq!(b.next(), Next::Drive);
        assert!(b.cancel("stop"));
        assert_eq!(b.actions[1].status, Status::Failed);
        assert!(b.nodes.is_empty() && b.edges.is_empty() && !b.busy());
        assert!(!b.cancel("again"), "nothing left to cancel");
    }

    #[test]
    fn orders_the_ward_cannot_hold_are_refused_with_their_kind() {
        let w = ward();
        let kind = |o: Order, here: [f64; 3]| {
            let mut b = Book::default();
            assert_eq!(b.take(o, here, &w, &any), Taken::Refused);
            let e = b.errors.last().unwrap().clone();
            (e.kind, e.description)
        };
        let (k, d) = kind(
            order(
                "o",
                0,
                vec![node("dock", 0, true, &[]), node("or_11", 2, true, &[])],
            ),
            DOCK,
        );
        assert_eq!(k, "validationError");
        assert!(d.contains("did you mean `or_1`"), "{d}");
        let (k, d) = kind(order("o", 0, vec![node("or_1", 0, true, &[])]), DOCK);
        assert_eq!(k, "orderError");
        assert!(d.contains("m from where the vehicle stands"), "{d}");
        let mut far = node("far", 2, true, &[]);
        far.node_position = Some(crate::vda::msg::NodePosition {
            x: 500.0,
            y: 2.0,
            theta: None,
            allowed_deviation_xy: None,
            allowed_deviation_theta: None,
            map_id: "ward".into(),
        });
        let (k, d) = kind(order("o", 0, vec![node("dock", 0, true, &[]), far]), DOCK);
        assert_eq!(k, "noRouteError");
        assert!(d.contains("off the map"), "{d}");
        let (k, _) = kind(order("o", 0, vec![node("dock", 0, false, &[])]), DOCK);
        assert_eq!(k, "validationError");
        let no = |_: &Action, _: &Stop| Err("cannot".to_string());
        let mut b = Book::default();
        let o = order("o", 0, vec![node("dock", 0, true, &["x"])]);
        assert_eq!(b.take(o, DOCK, &w, &no), Taken::Refused);
        assert_eq!(b.errors[0].kind, "orderError");
        assert!(
            b.errors[0]
                .references
                .iter()
                .any(|(k, v)| k == "actionId" && v == "x")
        );
    }

    #[test]
    fn mutated_orders_are_refused_or_taken_never_a_panic() {
        let w = ward();
        let me = crate::vda::msg::Identity {
            interface: "uagv".into(),
            manufacturer: "errand".into(),
            serial: "r1".into(),
            protocol: Default::default(),
        };
        let good = r#"{"headerId":1,"timestamp":"t","version":"2.1.0","manufacturer":"errand","serialNumber":"r1","orderId":"o","orderUpdateId":0,"nodes":[{"nodeId":"dock","sequenceId":0,"released":true,"actions":[]},{"nodeId":"or_1","sequenceId":2,"released":true,"nodePosition":{"x":3.25,"y":9.75,"mapId":"ward","allowedDeviationXY":0.5},"actions":[{"actionType":"pick","actionId":"p","blockingType":"HARD","actionParameters":[{"key":"loadId","value":"scissors-mayo"}]}]}],"edges":[{"edgeId":"e","sequenceId":1,"released":true,"startNodeId":"dock","endNodeId":"or_1","maxSpeed":0.3,"actions":[]}]}"#;
        let mut rng = crate::rng::Rng::new(5050);
        let (mut taken, mut refused) = (0, 0);
        let specials: [&[u8]; 8] = [
            b"18446744073709551615",
            b"-1",
            b"1e308",
            b"null",
            b"[]",
            b"{}",
            b"\"\"",
            b"NaN",
        ];
        for _ in 0..3000 {
            let mut bytes = good.as_bytes().to_vec();
            for _ in 0..1 + rng.below(3) {
                if bytes.is_empty() {
                    break;
                }
                let at = rng.below(bytes.len());
                match rng.below(4) {
                    0 => bytes.truncate(at),
                    1 => bytes[at] = (rng.below(95) + 32) as u8,
                    2 => {
                        let sp = specials[rng.below(specials.len())];
                        bytes.splice(at..at, sp.iter().copied());
                    }
                    _ => {
                        let n = (at + 1 + rng.below(8)).min(bytes.len());
                        bytes.drain(at..n);
                    }
                }
            }
            let mut b = Book::default();
            match crate::vda::msg::read::<Order>(&bytes, &me, "order") {
                Ok(o) => match b.take(o, DOCK, &w, &any) {
                    Taken::Refused => refused += 1,
                    _ => {
                        taken += 1;
                        // Whatever was taken can be driven and cancelled.
                        for _ in 0..10 {
                            if b.next() == Next::Drive {
                                b.arrive();
                            }
                        }
                        b.cancel("test");
                    }
                },
                Err(_) => refused += 1,
            }
        }
        assert!(taken > 0 && refused > 0, "{taken} taken, {refused} refused");
    }
}
