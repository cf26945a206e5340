//! Instant actions (§6.9): pause and resume, cancel, the state and factsheet on request, and
//! `initPosition`; each finished or failed at once, except a `cancelOrder` that waits for the
//! step under way to stop.

use super::report::INSTANT_ACTIONS;
use super::{Halt, Vehicle};
use crate::vda::msg::Action;
use crate::vda::order::{Status, VdaError, map_id};

impl Vehicle<'_> {
    /// An instant action (§6.9).
    pub(super) fn instant(&mut self, a: Action, header_id: u64) {
        let idx = self.book.add_instant(a.clone());
        // §7.1's references for an error this action causes, as a master control matches them.
        let refs = vec![
            ("headerId".to_string(), header_id.to_string()),
            ("topic".to_string(), "instantActions".to_string()),
            ("actionId".to_string(), a.action_id.clone()),
            ("actionType".to_string(), a.action_type.clone()),
        ];
        let result: Result<Option<String>, String> = match a.action_type.as_str() {
            "startPause" => {
                self.paused = true;
                if self.driving_step() {
                    self.stop_step(Halt::Pause);
                }
                Ok(None)
            }
            "stopPause" => {
                self.paused = false;
                Ok(None)
            }
            "stateRequest" => Ok(None),
            "factsheetRequest" => {
                self.factsheet();
                Ok(None)
            }
            "cancelOrder" => {
                let why = format!(
                    "cancelled by master control (cancelOrder `{}`)",
                    a.action_id
                );
                if !self.book.busy() {
                    self.book.report(VdaError::warning(
                        "noOrderToCancel",
                        "cancelOrder: the vehicle has no order running".into(),
                        refs.clone(),
                    ));
                    Err("no order to cancel".into())
                } else if self.halt.is_some() {
                    // §6.8.4: the vehicle stops first; the order's nodes, edges and actions
                    // stay as they are until it has, then the order ends and the cancel is
                    // FINISHED (`step`).
                    self.stop_step(Halt::Cancel);
                    self.cancelling.push((a.action_id.clone(), why));
                    self.set_action(&a.action_id, Status::Running, None);
                    return;
                } else {
                    self.book.cancel(&why);
                    Ok(None)
                }
            }
            "initPosition" => self.init_position(&a),
            other => {
                let known: Vec<&str> = INSTANT_ACTIONS.iter().map(|(n, _, _)| *n).collect();
                let hint = crate::diag::did_you_mean(other, known.iter().copied())
                    .map(|s| format!(" (did you mean `{s}`?)"))
                    .unwrap_or_default();
                let why = format!(
                    "instant action `{other}` is not one this vehicle has{hint}; it has {}",
                    known.join(", ")
                );
                Err(why)
            }
        };
        if let Err(why) = &result
            && a.action_type != "cancelOrder"
        {
            // A failed instant action is an error too (noOrderToCancel said itself).
            self.book
                .report(VdaError::warning("instantActionError", why.clone(), refs));
        }
        if let Some(s) = self.book.actions.get_mut(idx) {
            match result {
                Ok(r) => {
                    s.status = Status::Finished;
                    s.result = r;
                }
                Err(why) => {
                    s.status = Status::Failed;
                    s.result = Some(why);
                }
            }
        }
    }

    /// `initPosition`: only standing still, on the ward's map, on free floor.
    fn init_position(&mut self, a: &Action) -> Result<Option<String>, String> {
        if self.halt.is_some() {
            return Err(
                "initPosition while the vehicle drives or acts; send it when it stands".into(),
            );
        }
        let (Some(x), Some(y)) = (a.number("x"), a.number("y")) else {
            return Err("initPosition needs the numbers x and y".into());
        };
        let theta = a.number("theta").unwrap_or(self.pose[2]);
        let map = map_id(&self.cfg.ward);
        if let Some(m) = a.param("mapId").filter(|m| *m != map) {
            return Err(format!(
                "initPosition on map `{m}`; this vehicle's ward has map `{map}`"
            ));
        }
        if let Some(why) = self.cfg.ward.problem_at(x, y) {
            return Err(format!("initPosition: {why}"));
        }
        if !theta.is_finite() {
            return Err("initPosition: theta is not a finite number".into());
        }
        self.pose = [x, y, crate::geom::wrap_angle(theta)];
        if let Some(n) = a.param("lastNodeId") {
            self.book.last_node_id = n;
        }
        Ok(Some(format!("pose set to ({x:.3}, {y:.3}, {theta:.3})")))
    }
}
