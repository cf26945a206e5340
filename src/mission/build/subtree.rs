//! `subtree:`: another mission file included in place, its parameters bound.

use super::*;

impl<'a> Builder<'a> {
    pub(super) fn subtree(
        &mut self,
        ctx: Ctx,
        key: &Key,
        args: &[(&'static ArgSpec, &Value)],
        children: &mut Vec<NodeId>,
        path: &str,
    ) -> Option<NodeKind> {
        let get = |name: &str| arg_named(args, name);
        let (_, file_v) = get("file")?;
        let Some(rel) = file_v.as_str() else {
            let msg = format!("`file` is a path, found {}", file_v.describe());
            self.err(
                ctx,
                "mission::subtree_file",
                file_v.span,
                msg,
                "expected a path",
            );
            return None;
        };
        let dir = self.docs.docs[ctx.doc]
            .path
            .parent()
            .map(std::path::Path::to_path_buf)
            .unwrap_or_default();
        let target = super::super::library::target(&dir, rel);
        let Some(sub) = self.docs.index_of(&target) else {
            return None; // reported while loading
        };
        let inner_scope = self.scopes.len();
        // The included mission's parameters, to check the bindings against.
        let (root, header) = self.mission(sub, path)?;
        children.push(root);
        let mut bindings = Vec::new();
        let mut ok = true;
        if let Some((_, pv)) = get("params") {
            match pv.as_map() {
                Some(entries) => {
                    for (k, v) in entries {
                        match header.params.iter().find(|p| p.name == k.name) {
                            Some(p) => {
                                let spec = ArgSpec::required("param", ArgType::Value(p.ty), "");
                                match self.arg_in(ctx, &spec, v, "subtree", &k.name) {
                                    Some(a) => bindings.push((k.name.clone(), a)),
                                    None => ok = false,
                                }
                            }
                            None => {
                                ok = false;
                                let sub_name = header.name.clone();
                                let msg =
                                    format!("mission `{sub_name}` has no parameter `{}`", k.name);
                                self.err(
                                    ctx,
                                    "mission::subtree_param",
                                    k.span,
                                    msg,
                                    "unknown parameter",
                                );
                                let names: Vec<&str> =
                                    header.params.iter().map(|p| p.name.as_str()).collect();
                                match did_you_mean(&k.name, names.iter().copied()) {
                                    Some(s) => self.help(format!("did you mean `{s}`?")),
                                    None if names.is_empty() => {
                                        self.help(format!("`{sub_name}` takes no parameters"))
                                    }
                                    None => {
                                        self.help(format!("its parameters: {}", names.join(", ")))
                                    }
                                }
                            }
                        }
                    }
                }
                None => {
                    let msg = format!(
                        "`params` maps the subtree's parameters to values, found {}",
                        pv.describe()
                    );
                    self.err(
                        ctx,
                        "mission::subtree_param",
                        pv.span,
                        msg,
                        "expected a mapping",
                    );
                    ok = false;
                }
            }
        }
        for p in &header.params {
            if p.default.is_none() && !bindings.iter().any(|(n, _)| *n == p.name) {
                ok = false;
                let msg = format!("subtree `{}` needs its parameter `{}`", header.name, p.name);
                self.err(
                    ctx,
                    "mission::subtree_param",
                    key.span,
                    msg,
                    "parameter not given",
                );
                self.help(format!("add `params: {{ {}: ... }}`", p.name));
            }
        }
        ok.then(|| NodeKind::Subtree {
            file: rel.to_string(),
            mission: header.name,
            bindings,
            inner_scope,
        })
    }
}
