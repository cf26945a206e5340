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
    bins.extend(check_back_to_pile(tree));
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
fn check_back_to_pile(tree: &Tree) -> Vec<Diagnostic> {
    use crate::bt::{Arg, NodeKind};
    let literal = |node: &crate::bt::Node, name: &str| -> Option<rhai::Dynamic> {
        let NodeKind::Action { args, .. } = &node.kind else {
            return None;
        };
        match &args.iter().find(|a| a.name == name)?.value {
            Arg::Lit(d) => Some(d.clone()),
            Arg::Ref(r) if node.scope == 0 => tree
                .params
                .iter()
                .find(|p| &p.name == r)
                .and_then(|p| p.default.clone()),
            Arg::Ref(_) => None,
        }
    };
    fn walk(
        tree: &Tree,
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
            NodeKind::Sequence | NodeKind::ReactiveSequence | NodeKind::Subtree { .. } => {
                kids.iter().fold(w, |w, &c| walk(tree, c, w, literal, out))
            }
            NodeKind::Fallback | NodeKind::ReactiveFallback | NodeKind::Parallel { .. } => {
                let mut end: Option<Whereabouts> = None;
                for &c in &kids {
                    let e = walk(tree, c, w.clone(), literal, out);
                    end = Some(end.map_or(e.clone(), |x| x.meet(&e)));
                }
                end.map_or(w.clone(), |e| e.meet(&w).meet(&e))
            }
            NodeKind::Retry { .. } | NodeKind::Repeat { .. } => {
                let once = kids
                    .iter()
                    .fold(w.clone(), |w, &c| walk(tree, c, w, literal, out));
                // A second time round starts from what the first may have left.
                let again = w.meet(&once);
                let twice = kids
                    .iter()
                    .fold(again.clone(), |w, &c| walk(tree, c, w, literal, out));
                again.meet(&twice)
            }
            _ => kids.iter().fold(w, |w, &c| walk(tree, c, w, literal, out)),
        }
    }
    let mut out = Vec::new();
    walk(tree, tree.root, Whereabouts::default(), &literal, &mut out);
    // A node met twice (a loop's body) says it once.
    let mut seen = std::collections::HashSet::new();
    out.into_iter()
        .filter(|(id, _)| seen.insert(*id))
        .map(|(_, d)| d)
        .collect()
}

fn check_bins(tree: &Tree, ward: &Ward) -> Vec<Diagnostic> {
    use crate::bt::{Arg, NodeKind};
    let Some(lib) = &ward.library else {
        return Vec::new();
    };
    let resolve = |arg: &Arg, scope: usize| -> Option<String> {
        let text = match arg {
            Arg::Lit(d) => d.clone().into_string().ok(),
            Arg::Ref(name) if scope == 0 => tree
                .params
                .iter()
                .find(|p| &p.name == name)
                .and_then(|p| p.default.clone())
                .and_then(|d| d.into_string().ok()),
            Arg::Ref(_) => None,
        }?;
        (!text.trim().is_empty()).then_some(text)
    };
    let arg_of = |node: &crate::bt::Node, name: &str| -> Option<String> {
        match &node.kind {
            NodeKind::Action { args, .. } => args
                .iter()
                .find(|a| a.name == name)
                .and_then(|a| resolve(&a.value, node.scope)),
            _ => None,
        }
    };
    let is = |node: &crate::bt::Node, action: &str| matches!(&node.kind, NodeKind::Action { action: a, .. } if a == action);
    // The one instrument the mission identifies by name, if it names exactly one.
    let mut items: Vec<String> = tree
        .nodes
        .iter()
        .filter(|n| is(n, "identify"))
        .filter_map(|n| arg_of(n, "item"))
        .collect();
    items.sort();
    items.dedup();
    let fetches_one = tree
        .nodes
        .iter()
        .filter(|n| is(n, "identify"))
        .all(|n| arg_of(n, "item").is_some() || arg_of(n, "on").is_some());
    let kind = match (items.as_slice(), fetches_one) {
        ([one], true) => lib.instrument(one).map(|i| (one.clone(), i.kind.clone())),
        _ => None,
    };
    let mut out = Vec::new();
    for node in tree.nodes.iter().filter(|n| is(n, "deliver")) {
        let (Some(at), Some(loc)) = (arg_of(node, "at"), node.loc.as_ref()) else {
            continue;
        };
        let Some(dest) = ward.location(&at) else {
            continue;
        };
        if dest.bins.is_empty() {
            continue;
        }
        let bin = arg_of(node, "bin");
        let (want, why) = match (&bin, &kind) {
            (Some(b), _) => (b.clone(), format!("no bin `{b}`")),
            (None, Some((id, k))) => (k.clone(), format!("no bin for {k}, the kind of {id}")),
            (None, None) => continue,
        };
        if !dest.bins.contains(&want) {
            out.push(
                Diagnostic::at(
                    "mission::no_bin",
                    &loc.file,
                    loc.span,
                    format!("{at} has {why}"),
                    "delivered here",
                )
                .with_help(format!("{at}'s bins: {}", dest.bins.join(", "))),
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
