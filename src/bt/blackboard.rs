//! The typed blackboard: one Rhai `Scope` per mission scope (the root mission and each subtree),
//! so conditions and scripts run on it directly, without copying values in and out.
//!
//! Invariants: every variable a scope will ever hold is declared in the tree, with a type;
//! parameters are constants; after a script runs, every variable still has its declared type
//! (checked by [`Blackboard::check_types`]).

use rhai::{Dynamic, Scope};

use super::tree::{ScopeDecl, Tree};

/// The blackboard of one mission run.
pub struct Blackboard {
    scopes: Vec<Scope<'static>>,
    decls: Vec<ScopeDecl>,
}

impl Blackboard {
    /// A blackboard with every scope of `tree` at its initial values.
    pub fn new(tree: &Tree) -> Self {
        let decls = tree.scopes.clone();
        let scopes = decls.iter().map(fill).collect();
        Blackboard { scopes, decls }
    }

    /// Resets scope `i` to its initial values, with `bindings` as its parameters (a subtree start).
    pub(super) fn restart(&mut self, i: usize, bindings: Vec<(String, Dynamic)>) {
        let decl = &self.decls[i];
        let scope = &mut self.scopes[i];
        scope.clear();
        for v in &decl.vars {
            let value = bindings
                .iter()
                .find(|(n, _)| *n == v.name)
                .map_or_else(|| v.initial.clone(), |(_, d)| d.clone());
            if v.constant {
                scope.push_constant_dynamic(v.name.clone(), value);
            } else {
                scope.push_dynamic(v.name.clone(), value);
            }
        }
    }

    /// Scope `i`, for reading and for scripts.
    pub fn scope_mut(&mut self, i: usize) -> &mut Scope<'static> {
        &mut self.scopes[i]
    }

    /// Scope `i`.
    pub fn scope(&self, i: usize) -> &Scope<'static> {
        &self.scopes[i]
    }

    /// The value of `name` in scope `i`.
    pub fn get(&self, i: usize, name: &str) -> Option<&Dynamic> {
        self.scopes[i].get(name)
    }

    /// The first variable of scope `i` whose value no longer has its declared type, with a message.
    pub fn check_types(&self, i: usize) -> Result<(), String> {
        let scope = &self.scopes[i];
        for v in &self.decls[i].vars {
            if let Some(value) = scope.get(&v.name)
                && !value.is_unit()
                && !v.ty.holds(value)
            {
                return Err(format!(
                    "`{}` is declared {} but now holds {} ({})",
                    v.name,
                    v.ty.name(),
                    value.type_name(),
                    value
                ));
            }
        }
        Ok(())
    }

    /// Every variable of scope 0 (the mission's own), for summaries.
    pub fn root_values(&self) -> Vec<(String, Dynamic)> {
        self.scopes[0]
            .iter()
            .map(|(n, _, v)| (n.to_string(), v))
            .collect()
    }
}

fn fill(decl: &ScopeDecl) -> Scope<'static> {
    let mut scope = Scope::with_capacity(decl.vars.len());
    for v in &decl.vars {
        if v.constant {
            scope.push_constant_dynamic(v.name.clone(), v.initial.clone());
        } else {
            scope.push_dynamic(v.name.clone(), v.initial.clone());
        }
    }
    scope
}
