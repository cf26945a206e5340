//! A mission against the ward it runs in: the locations, poses and instruments it names, a bin
//! at each destination for what it fetches, and its parameters' values. [`prepare`] is what
//! `run` and `serve` both do before a mission may move the robot.

use crate::bt::Tree;
use crate::diag::{Diagnostic, Loc};
use crate::world::Ward;

/// The mission `template` with `params` applied (`--param item=…`, a request's `FETCH … FROM …
/// TO …`), ready to run in `ward`: every parameter has a value and everything the mission names
/// is in the ward. `Err`: every problem, parameters first.
pub fn prepare(
    template: &Tree,
    ward: &Ward,
    params: &[(String, String)],
) -> Result<Tree, Vec<Diagnostic>> {
    let mut tree = template.clone();
    super::apply_params(&mut tree, params)?;
    let mut problems = super::missing_params(&tree);
    problems.extend(check_in_ward(&tree, ward));
    if problems.is_empty() {
        Ok(tree)
    } else {
        Err(problems)
    }
}

/// Everything [`prepare`] checks against the ward, for a mission whose parameters may still be
/// open (`serve` checks its template once at the start): the parameters' values first, then
/// what the tree itself names.
pub fn check_in_ward(tree: &Tree, ward: &Ward) -> Vec<Diagnostic> {
    let mut problems = check_param_locations(tree, ward);
    problems.extend(check_ward(tree, ward));
    problems
}

/// Checks the mission against the ward: every location it names must be in the library and
/// usable by the robot (on the map, on free floor, reachable from the dock). Each problem points
/// at the mission line that names the location.
pub fn check_ward(tree: &Tree, ward: &Ward) -> Vec<Diagnostic> {
    let mut bins = check_bins(tree, ward);
    bins.extend(check_back_to_pile(tree, ward));
    names_and_poses(
        &tree.locations_used,
        &tree.items_used,
        &tree.poses_used,
        bins,
        ward,
    )
}

/// The same check for the names and poses a mission uses when its tree could not be built
/// (bins are left out: they need the tree).
pub fn check_used(
    locations: &[(String, Loc)],
    items: &[(String, Loc)],
    poses: &[([f64; 3], Loc)],
    ward: &Ward,
) -> Vec<Diagnostic> {
    names_and_poses(locations, items, poses, Vec::new(), ward)
}

fn names_and_poses(
    locations: &[(String, Loc)],
    items: &[(String, Loc)],
    poses: &[([f64; 3], Loc)],
    bins: Vec<Diagnostic>,
    ward: &Ward,
) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    for (pose, loc) in poses {
        if let Some(p) = ward.problem_at(pose[0], pose[1]) {
            out.push(
                Diagnostic::at(
                    "mission::unusable_pose",
                    &loc.file,
                    loc.span,
                    format!("this pose cannot be reached: {p}"),
                    "this pose",
                )
                .with_help("poses are [x, y, theta] in map metres and radians, on free floor"),
            );
        }
    }
    if let Some(lib) = &ward.library {
        for (id, loc) in items {
            if lib.instrument(id).is_none() {
                let mut d = Diagnostic::at(
                    "mission::unknown_item",
                    &loc.file,
                    loc.span,
                    format!("unknown instrument `{id}`"),
                    "not in the template library",
                );
                d = match lib.suggest(id) {
                    Some(s) => d.with_help(format!("did you mean `{s}`?")),
                    None => d.with_help(format!("{} lists the instruments", lib.file.name())),
                };
                out.push(d);
            }
        }
    }
    out.extend(bins);
    for (name, loc) in locations {
        match ward.location(name) {
            None => {
                let mut d = Diagnostic::at(
                    "mission::unknown_location",
                    &loc.file,
                    loc.span,
                    format!("unknown location `{name}`"),
                    "not in the location library",
                );
                d = match crate::diag::did_you_mean(name, ward.names()) {
                    Some(s) => d.with_help(format!("did you mean `{s}`?")),
                    None => d.with_help(format!(
                        "{} has: {}",
                        ward.file.name(),
                        ward.names().collect::<Vec<_>>().join(", ")
                    )),
                };
                out.push(d);
            }
            Some(l) => {
                if let Some(p) = &l.problem {
                    out.push(
                        Diagnostic::at(
                            "mission::unusable_location",
                            &loc.file,
                            loc.span,
                            format!("location `{name}` cannot be used: {p}"),
                            "named here",
                        )
                        .with_help(format!("fix its pose in {}", ward.file.name())),
                    );
                }
            }
        }
    }
    out
}

/// A mission that fetches one known instrument and delivers it to a destination with bins
/// needs a bin there for the instrument's kind (or the bin it names): caught before the drive.
/// Where the robot stands as far as `check` can tell (a location's name), and where it last
/// picked an instrument.
#[derive(Clone, Default, PartialEq)]
struct Whereabouts {
    at: Option<String>,
    picked: Option<String>,
}

impl Whereabouts {
    /// What holds after one of two ways: only what both agree on.
    fn meet(&self, other: &Whereabouts) -> Whereabouts {
        let same = |a: &Option<String>, b: &Option<String>| if a == b { a.clone() } else { None };
        Whereabouts {
            at: same(&self.at, &other.at),
            picked: same(&self.picked, &other.picked),
        }
    }
}

/// A `place` where the robot stands where it picked the instrument puts it back on the same
/// pile (a new user's mission re-picked one needle holder 15 times): refused unless the place
/// says `onto_pile: true`. Followed along the tree as it runs: sequences in order, each branch
/// of a fallback or parallel from where it begins, loops twice; where ways disagree, nothing is
/// known and nothing is refused.
fn check_back_to_pile(tree: &Tree, ward: &Ward) -> Vec<Diagnostic> {
    use crate::bt::NodeKind;
    let literal = |node: &crate::bt::Node, name: &str| arg_value(tree, node, name);
    fn walk(
        tree: &Tree,
        ward: &Ward,
        id: crate::bt::NodeId,
        w: Whereabouts,
        literal: &dyn Fn(&crate::bt::Node, &str) -> Option<rhai::Dynamic>,
        out: &mut Vec<(crate::bt::NodeId, Diagnostic)>,
    ) -> Whereabouts {
        let node = tree.node(id);
        let kids = node.children.clone();
        match &node.kind {
            NodeKind::Action { action, .. } => match action.as_str() {
                "navigate" => Whereabouts {
                    at: literal(node, "to").and_then(|d| d.into_string().ok()),
                    ..w
                },
                "dock" => Whereabouts { at: None, ..w },
                "identify" => {
                    // Trays are at source locations: an identify anywhere else finds none.
                    if let Some(at) = &w.at
                        && let Some(l) = ward.location(at)
                        && l.kind != crate::world::LocationKind::Source
                        && let Some(loc) = blame(tree, node)
                    {
                        let sources: Vec<&str> = ward
                            .locations
                            .iter()
                            .filter(|l| l.kind == crate::world::LocationKind::Source)
                            .map(|l| l.name.as_str())
                            .collect();
                        out.push((
                            id,
                            Diagnostic::at(
                                "mission::no_tray",
                                &loc.file,
                                loc.span,
                                format!(
                                    "this identify looks at the tray at {at}, which has none (it is a {} location)",
                                    l.kind.name()
                                ),
                                "looks for a tray here",
                            )
                            .with_help(format!(
                                "trays are at the ward's source locations: {}",
                                sources.join(", ")
                            )),
                        ));
                    }
                    w
                }
                "pick" => Whereabouts {
                    picked: w.at.clone(),
                    ..w
                },
                "place" => {
                    let on_purpose = literal(node, "onto_pile")
                        .and_then(|d| d.as_bool().ok())
                        .unwrap_or(false);
                    if let (Some(at), Some(loc), false) = (&w.at, &node.loc, on_purpose)
                        && w.picked.as_ref() == Some(at)
                    {
                        out.push((
                            id,
                            Diagnostic::at(
                                "mission::back_to_pile",
                                &loc.file,
                                loc.span,
                                format!(
                                    "this place puts the instrument back where it was picked, at {at}"
                                ),
                                "placed where it was picked",
                            )
                            .with_help(
                                "navigate to where it goes first (a staging table, or an exception bin for one a person must see); write `place: { onto_pile: true }` to put it back on purpose",
                            ),
                        ));
                    }
                    Whereabouts { picked: None, ..w }
                }
                "deliver" => Whereabouts { picked: None, ..w },
                _ => w,
            },
            NodeKind::Sequence
            | NodeKind::ReactiveSequence
            | NodeKind::SequenceWithMemory
            | NodeKind::Subtree { .. } => kids
                .iter()
                .fold(w, |w, &c| walk(tree, ward, c, w, literal, out)),
            // The condition, then one of the branches (or none, with no else).
            NodeKind::IfThenElse | NodeKind::WhileDoElse => {
                let Some((&cond, branches)) = kids.split_first() else {
                    return w;
                };
                let after = walk(tree, ward, cond, w, literal, out);
                let then = branches.first().map_or(after.clone(), |&c| {
                    walk(tree, ward, c, after.clone(), literal, out)
                });
                let other = branches.get(1).map_or(after.clone(), |&c| {
                    walk(tree, ward, c, after.clone(), literal, out)
                });
                then.meet(&other)
            }
            NodeKind::Fallback
            | NodeKind::ReactiveFallback
            | NodeKind::Parallel { .. }
            | NodeKind::ParallelAll { .. } => {
                let mut end: Option<Whereabouts> = None;
                for &c in &kids {
                    let e = walk(tree, ward, c, w.clone(), literal, out);
                    end = Some(end.map_or(e.clone(), |x| x.meet(&e)));
                }
                end.map_or(w.clone(), |e| e.meet(&w).meet(&e))
            }
            NodeKind::Retry { .. } | NodeKind::Repeat { .. } | NodeKind::Recovery { .. } => {
                let once = kids
                    .iter()
                    .fold(w.clone(), |w, &c| walk(tree, ward, c, w, literal, out));
                // A second time round starts from what the first may have left.
                let again = w.meet(&once);
                let twice = kids
                    .iter()
                    .fold(again.clone(), |w, &c| walk(tree, ward, c, w, literal, out));
                again.meet(&twice)
            }
            _ => kids
                .iter()
                .fold(w, |w, &c| walk(tree, ward, c, w, literal, out)),
        }
    }
    let mut out = Vec::new();
    walk(
        tree,
        ward,
        tree.root,
        Whereabouts::default(),
        &literal,
        &mut out,
    );
    // A node met twice (a loop's body) says it once, and so do two nodes of one subtree
    // blamed on the line that includes it.
    let mut seen = std::collections::HashSet::new();
    let mut said = std::collections::HashSet::new();
    out.into_iter()
        .filter(|(id, _)| seen.insert(*id))
        .filter(|(_, d)| said.insert(d.one_line()))
        .map(|(_, d)| d)
        .collect()
}

/// The value an argument of an action node has before the run: a literal, or a parameter's
/// (after `--param`), followed through the subtrees that bind it; `None` for a blackboard
/// variable (known only while running).
fn arg_value(tree: &Tree, node: &crate::bt::Node, name: &str) -> Option<rhai::Dynamic> {
    let crate::bt::NodeKind::Action { args, .. } = &node.kind else {
        return None;
    };
    value_in(
        tree,
        node.scope,
        &args.iter().find(|a| a.name == name)?.value,
        0,
    )
}

fn value_in(
    tree: &Tree,
    scope: usize,
    arg: &crate::bt::Arg,
    depth: usize,
) -> Option<rhai::Dynamic> {
    use crate::bt::{Arg, NodeKind};
    match arg {
        Arg::Lit(d) => Some(d.clone()),
        Arg::Ref(r) if scope == 0 => tree
            .params
            .iter()
            .find(|p| &p.name == r)
            .and_then(|p| p.default.clone()),
        Arg::Ref(r) if depth < 64 => {
            // The subtree node that opens this scope: its binding for the parameter, or the
            // parameter's default.
            let (outer, bound) = tree.nodes.iter().find_map(|n| match &n.kind {
                NodeKind::Subtree {
                    bindings,
                    inner_scope,
                    ..
                } if *inner_scope == scope => {
                    Some((n.scope, bindings.iter().find(|(b, _)| b == r)))
                }
                _ => None,
            })?;
            match bound {
                Some((_, a)) => value_in(tree, outer, a, depth + 1),
                None => tree
                    .scopes
                    .get(scope)?
                    .vars
                    .iter()
                    .find(|v| &v.name == r && v.constant)
                    .map(|v| v.initial.clone()),
            }
        }
        Arg::Ref(_) => None,
    }
}

/// Where a node's problem is shown: the node itself when a technician's file holds it, else
/// (a node of errand's library) the subtree node that includes it.
fn blame(tree: &Tree, node: &crate::bt::Node) -> Option<Loc> {
    use crate::bt::NodeKind;
    let mut scope = node.scope;
    let mut loc = node.loc.clone();
    for _ in 0..64 {
        if scope == 0 {
            return loc;
        }
        let outer = tree.nodes.iter().find(
            |n| matches!(&n.kind, NodeKind::Subtree { inner_scope, .. } if *inner_scope == scope),
        )?;
        if loc
            .as_ref()
            .is_none_or(|l| l.file.name().starts_with("errand:"))
        {
            loc = outer.loc.clone();
        }
        scope = outer.scope;
    }
    loc
}

/// Each `deliver` needs a bin at its destination for what it delivers (or the bin it names):
/// what it delivers is what the `identify` before it looked for (its `item`, or its `kind`),
/// followed through subtrees and parameters, `--param`s included. Caught before the robot moves
/// (the same mission failed after 185 s, the instrument still held).
fn check_bins(tree: &Tree, ward: &Ward) -> Vec<Diagnostic> {
    use crate::bt::NodeKind;
    let Some(lib) = &ward.library else {
        return Vec::new();
    };
    let text = |node: &crate::bt::Node, name: &str| -> Option<String> {
        let t = arg_value(tree, node, name)?.into_string().ok()?;
        (!t.trim().is_empty()).then_some(t)
    };
    let is = |node: &crate::bt::Node, action: &str| matches!(&node.kind, NodeKind::Action { action: a, .. } if a == action);
    // What the latest identify looked for: (the instrument, when named; its kind).
    let mut wanted: Option<(Option<String>, String)> = None;
    let mut out = Vec::new();
    for node in &tree.nodes {
        if is(node, "identify") {
            // Digging out what lies on it, or an unreadable part: not what is delivered.
            let digging = text(node, "on").is_some()
                || text(node, "on_kind").is_some()
                || text(node, "kind").is_none()
                    && text(node, "item").is_none()
                    && arg_value(tree, node, "unknown").and_then(|d| d.as_bool().ok())
                        == Some(true);
            if digging {
                continue;
            }
            wanted = match (text(node, "item"), text(node, "kind")) {
                (Some(id), _) => lib.instrument(&id).map(|i| (Some(id), i.kind.clone())),
                (None, Some(k)) => Some((None, k)),
                (None, None) => None,
            };
            continue;
        }
        if !is(node, "deliver") {
            continue;
        }
        let (Some(at), Some(loc)) = (text(node, "at"), blame(tree, node)) else {
            continue;
        };
        let Some(dest) = ward.location(&at) else {
            continue;
        };
        if dest.bins.is_empty() {
            continue;
        }
        let (want, why) = match (text(node, "bin"), &wanted) {
            (Some(b), _) => (b.clone(), format!("no bin `{b}`")),
            (None, Some((Some(id), k))) => (k.clone(), format!("no bin for {k}, the kind of {id}")),
            (None, Some((None, k))) => (k.clone(), format!("no bin for {k}")),
            (None, None) => continue,
        };
        if !dest.bins.contains(&want) {
            let takers: Vec<&str> = ward
                .locations
                .iter()
                .filter(|l| {
                    l.bins.contains(&want) && l.kind == crate::world::LocationKind::Destination
                })
                .map(|l| l.name.as_str())
                .collect();
            let elsewhere = if takers.is_empty() {
                String::new()
            } else {
                format!("; {want} goes to {}", takers.join(", "))
            };
            out.push(
                Diagnostic::at(
                    "mission::no_bin",
                    &loc.file,
                    loc.span,
                    format!("{at} has {why}"),
                    "delivered here",
                )
                .with_help(format!(
                    "{at}'s bins: {}{elsewhere}: deliver it there, or fetch an instrument of a kind {at} takes",
                    dest.bins.join(", ")
                )),
            );
        }
    }
    out
}

/// Checks the values of the root mission's location and instrument parameters (after
/// `--param` overrides) against the ward and its template library.
pub fn check_param_locations(tree: &Tree, ward: &Ward) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    for p in &tree.params {
        if p.ty == crate::world::types::ITEM
            && let (Some(lib), Some(id)) = (
                &ward.library,
                p.default
                    .as_ref()
                    .and_then(|d| d.clone().into_string().ok()),
            )
            && lib.instrument(&id).is_none()
        {
            let mut d = Diagnostic::new(
                "param::item",
                format!("parameter `{}`: unknown instrument `{id}`", p.name),
            );
            if let Some(s) = lib.suggest(&id) {
                d = d.with_help(format!("did you mean `{s}`?"));
            }
            out.push(d);
        }
        if !matches!(
            p.ty,
            crate::world::types::LOCATION | crate::world::types::PLACE
        ) {
            continue;
        }
        let Some(name) = p
            .default
            .as_ref()
            .and_then(|d| d.clone().into_string().ok())
        else {
            continue;
        };
        if ward.location(&name).is_none() {
            let mut d = Diagnostic::new(
                "param::location",
                format!("parameter `{}`: unknown location `{name}`", p.name),
            );
            d = match crate::diag::did_you_mean(&name, ward.names()) {
                Some(s) => d.with_help(format!("did you mean `{s}`?")),
                None => d.with_help(format!(
                    "the ward's locations: {}",
                    ward.names().collect::<Vec<_>>().join(", ")
                )),
            };
            out.push(d);
        }
    }
    out
}
