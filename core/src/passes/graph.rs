//! The pass graph: a frame's passes, each with the targets it reads and the one it writes.
//!
//! **Takes** passes in any order, each naming its inputs and its output ([`TargetId`]s), and
//! the target that is the frame's image; **gives** them in dependency order, grouped into
//! stages: every pass of a stage reads only what earlier stages wrote, so the passes of a stage
//! run in parallel. A pass whose output nothing reads (directly or through other passes) is
//! dropped when the graph is built, so it is never run.
//!
//! Today's frames are the layer passes (one [`View`] each) and then the composite; a shadow map
//! is a view pass writing a [`TargetKind::Map`] that the layer passes read, a dynamic cube map
//! six of them.

use super::composite::CompositePlan;
use super::view::{View, Writes};
use crate::error::{Error, Result};

/// A frame-scoped target: what one pass writes and later passes read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct TargetId(pub u32);

/// What a target holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TargetKind {
    /// A layer: premultiplied colour and depth at the output's size (a [`super::LayerImage`]).
    Layer,
    /// A map that shading samples through the same samplers as an uploaded map: frame map
    /// `slot`, bound as map `maps.len() + slot` of [`crate::shade::Maps`].
    Map {
        /// Its place among the frame's maps.
        slot: u32,
    },
    /// A light's shadow map: window depths, frame shadow map `slot`.
    Shadow {
        /// Its place among the frame's shadow maps.
        slot: u32,
    },
    /// The frame's image.
    Image,
}

/// A target's name (for timings and errors) and kind.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// Name: a layer's name, a map's, or `image`.
    pub name: String,
    /// What it holds.
    pub kind: TargetKind,
}

/// How a composite pass combines the layers it reads.
#[derive(Debug, Clone, PartialEq)]
pub enum Compose {
    /// Stacked with `over` in the order read, the first at the bottom.
    Stack,
    /// The scene's composite expression ([`CompositePlan`]; its `Node::Layer(i)` is the `i`-th
    /// target read).
    Expression(CompositePlan),
}

/// What a pass does.
#[derive(Debug, Clone, PartialEq)]
pub enum PassKind {
    /// Renders a view (its [`View::writes`] says what into).
    View(View),
    /// Composites the layers read over the background into the frame's image.
    Composite(Compose),
}

/// One pass of a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Pass {
    /// Name, as timed: a layer's name, `composite`, later `shadow:<light>`.
    pub name: String,
    /// What it does.
    pub kind: PassKind,
    /// The targets it reads.
    pub reads: Vec<TargetId>,
    /// The target it writes.
    pub writes: TargetId,
}

/// A frame's passes in dependency order.
#[derive(Debug, Clone, PartialEq)]
pub struct PassGraph {
    targets: Vec<Target>,
    passes: Vec<Pass>,
    stages: Vec<Vec<usize>>,
    output: TargetId,
}

impl PassGraph {
    /// Orders `passes` (writing and reading `targets`) so that each runs after what it reads,
    /// keeping the given order among independent passes, and drops every pass that `output`
    /// does not depend on.
    ///
    /// # Errors
    /// [`Error::Internal`] (a bug in whoever built the graph) if a target id is out of range, a
    /// target is written twice or read but never written, a pass's kind does not fit its target
    /// (a view writes a layer or a map as its [`Writes`] says, a composite the image), or the
    /// passes form a cycle.
    pub fn new(targets: Vec<Target>, passes: Vec<Pass>, output: TargetId) -> Result<PassGraph> {
        let bug = |m: String| Error::Internal(format!("pass graph: {m}"));
        let n = targets.len();
        let valid = |t: TargetId| (t.0 as usize) < n;
        let mut writer: Vec<Option<usize>> = vec![None; n];
        for (k, p) in passes.iter().enumerate() {
            if !valid(p.writes) || p.reads.iter().any(|&t| !valid(t)) {
                return Err(bug(format!("pass `{}` names a target that does not exist", p.name)));
            }
            let kind = targets[p.writes.0 as usize].kind;
            let fits = match (&p.kind, kind) {
                (PassKind::View(v), TargetKind::Layer) => v.writes == Writes::ColorDepth,
                (PassKind::View(v), TargetKind::Map { .. }) => v.writes == Writes::DepthMap,
                (PassKind::View(v), TargetKind::Shadow { .. }) => v.writes == Writes::ShadowDepth,
                (PassKind::Composite(_), TargetKind::Image) => true,
                _ => false,
            };
            if !fits {
                return Err(bug(format!("pass `{}` cannot write {kind:?}", p.name)));
            }
            if writer[p.writes.0 as usize].replace(k).is_some() {
                return Err(bug(format!("target `{}` is written twice", targets[p.writes.0 as usize].name)));
            }
        }
        if !valid(output) || writer[output.0 as usize].is_none() {
            return Err(bug("nothing writes the frame's image".into()));
        }
        // What the output needs: walk back from it through the readers' inputs.
        let mut needed = vec![false; passes.len()];
        let mut todo = vec![output];
        while let Some(t) = todo.pop() {
            let Some(k) = writer[t.0 as usize] else {
                return Err(bug(format!(
                    "target `{}` is read but never written",
                    targets[t.0 as usize].name
                )));
            };
            if !std::mem::replace(&mut needed[k], true) {
                todo.extend(passes[k].reads.iter().copied());
            }
        }
        // Stages: a pass runs one stage after the latest of its inputs (longest path from a
        // pass that reads nothing); found by relaxing at most `passes` times.
        let mut stage: Vec<Option<usize>> = vec![None; passes.len()];
        for _ in 0..=passes.len() {
            let mut changed = false;
            for k in (0..passes.len()).filter(|&k| needed[k]) {
                let inputs: Option<Vec<usize>> =
                    passes[k].reads.iter().map(|t| writer[t.0 as usize].and_then(|w| stage[w])).collect();
                if let Some(s) = inputs.map(|s| s.into_iter().max().map_or(0, |m| m + 1))
                    && stage[k] != Some(s)
                {
                    stage[k] = Some(s);
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        if (0..passes.len()).any(|k| needed[k] && stage[k].is_none_or(|s| s >= passes.len())) {
            return Err(bug("the passes depend on each other in a cycle".into()));
        }
        let depth = stage.iter().flatten().max().map_or(0, |m| m + 1);
        let mut kept = Vec::new();
        let mut stages = vec![Vec::new(); depth];
        for (k, p) in passes.into_iter().enumerate() {
            if let (true, Some(s)) = (needed[k], stage[k]) {
                stages[s].push(kept.len());
                kept.push(p);
            }
        }
        let order: Vec<usize> = stages.iter().flatten().copied().collect();
        // Passes in run order, stages as index ranges into it.
        let mut slots: Vec<Option<Pass>> = kept.into_iter().map(Some).collect();
        let passes: Vec<Pass> = order.iter().filter_map(|&k| slots[k].take()).collect();
        let mut next = 0;
        let stages = stages
            .iter()
            .map(|s| {
                let r = (next..next + s.len()).collect();
                next += s.len();
                r
            })
            .collect();
        Ok(PassGraph { targets, passes, stages, output })
    }

    /// The passes in the order they run.
    pub fn passes(&self) -> &[Pass] {
        &self.passes
    }

    /// The stages, in order: indices into [`PassGraph::passes`] of passes that may run at once.
    pub fn stages(&self) -> &[Vec<usize>] {
        &self.stages
    }

    /// Every target (read or not).
    pub fn targets(&self) -> &[Target] {
        &self.targets
    }

    /// Target `t`.
    pub fn target(&self, t: TargetId) -> &Target {
        &self.targets[t.0 as usize]
    }

    /// The target holding the frame's image.
    pub fn output(&self) -> TargetId {
        self.output
    }

    /// How many frame maps the targets hold ([`TargetKind::Map`] slots).
    pub fn map_slots(&self) -> usize {
        self.targets.iter().filter(|t| matches!(t.kind, TargetKind::Map { .. })).count()
    }

    /// How many shadow maps the targets hold ([`TargetKind::Shadow`] slots).
    pub fn shadow_slots(&self) -> usize {
        self.targets.iter().filter(|t| matches!(t.kind, TargetKind::Shadow { .. })).count()
    }

    /// The pass that composites the frame's image.
    pub fn composite(&self) -> Option<(&Pass, &Compose)> {
        self.passes.iter().find_map(|p| match &p.kind {
            PassKind::Composite(c) if p.writes == self.output => Some((p, c)),
            _ => None,
        })
    }

    /// The view passes that write layers, in the order the composite reads them.
    pub fn layer_passes(&self) -> Vec<&Pass> {
        let Some((c, _)) = self.composite() else { return Vec::new() };
        c.reads.iter().filter_map(|&t| self.passes.iter().find(|p| p.writes == t)).collect()
    }

    /// The frame of the scene's camera: one view per layer, in stacking order, each writing a
    /// layer target, and the composite of them (`compose`) into the image.
    pub fn layers(views: Vec<(String, View)>, compose: Compose) -> Result<PassGraph> {
        PassGraph::frame(Vec::new(), views, compose)
    }

    /// [`PassGraph::layers`] after the shadow passes `shadows` (each writing shadow map slot
    /// `k`, its index), which every layer reads.
    pub fn frame(
        shadows: Vec<(String, View)>,
        views: Vec<(String, View)>,
        compose: Compose,
    ) -> Result<PassGraph> {
        let mut targets = Vec::with_capacity(shadows.len() + views.len() + 1);
        let mut passes = Vec::with_capacity(shadows.len() + views.len() + 1);
        for (k, (name, view)) in shadows.into_iter().enumerate() {
            targets.push(Target { name: name.clone(), kind: TargetKind::Shadow { slot: k as u32 } });
            passes.push(Pass { name, kind: PassKind::View(view), reads: vec![], writes: TargetId(k as u32) });
        }
        let shadow_reads: Vec<TargetId> = (0..targets.len() as u32).map(TargetId).collect();
        let mut layer_reads = Vec::with_capacity(views.len());
        for (name, view) in views {
            let t = TargetId(targets.len() as u32);
            targets.push(Target { name: name.clone(), kind: TargetKind::Layer });
            passes.push(Pass { name, kind: PassKind::View(view), reads: shadow_reads.clone(), writes: t });
            layer_reads.push(t);
        }
        let output = TargetId(targets.len() as u32);
        targets.push(Target { name: "image".into(), kind: TargetKind::Image });
        passes.push(Pass {
            name: "composite".into(),
            kind: PassKind::Composite(compose),
            reads: layer_reads,
            writes: output,
        });
        PassGraph::new(targets, passes, output)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::passes::view::FaceCulling;
    use crate::shade::interp::Mode;

    fn view(writes: Writes) -> View {
        View {
            view_proj: glam::DMat4::IDENTITY,
            eye: glam::Vec3::ZERO,
            width: 4,
            height: 4,
            samples_per_axis: 1,
            mode: Mode::Perspective,
            culling: FaceCulling::AsDrawn,
            objects: vec![],
            writes,
        }
    }

    fn target(name: &str, kind: TargetKind) -> Target {
        Target { name: name.into(), kind }
    }

    fn pass(name: &str, kind: PassKind, reads: &[u32], writes: u32) -> Pass {
        Pass {
            name: name.into(),
            kind,
            reads: reads.iter().map(|&t| TargetId(t)).collect(),
            writes: TargetId(writes),
        }
    }

    fn names(g: &PassGraph) -> Vec<Vec<&str>> {
        g.stages().iter().map(|s| s.iter().map(|&k| g.passes()[k].name.as_str()).collect()).collect()
    }

    #[test]
    fn passes_run_after_what_they_read_and_unread_ones_are_dropped() {
        let targets = vec![
            target("a", TargetKind::Layer),
            target("shadow", TargetKind::Map { slot: 0 }),
            target("unused", TargetKind::Map { slot: 1 }),
            target("image", TargetKind::Image),
            target("b", TargetKind::Layer),
        ];
        // Listed out of order: the layer reading the shadow map comes before it.
        let passes = vec![
            pass("a", PassKind::View(view(Writes::ColorDepth)), &[1], 0),
            pass("composite", PassKind::Composite(Compose::Stack), &[0, 4], 3),
            pass("unused", PassKind::View(view(Writes::DepthMap)), &[], 2),
            pass("shadow", PassKind::View(view(Writes::DepthMap)), &[], 1),
            pass("b", PassKind::View(view(Writes::ColorDepth)), &[], 4),
        ];
        let g = PassGraph::new(targets, passes, TargetId(3)).unwrap();
        assert_eq!(names(&g), vec![vec!["shadow", "b"], vec!["a"], vec!["composite"]]);
        assert_eq!(g.passes().len(), 4, "the map nothing reads is not rendered");
        let layers: Vec<&str> = g.layer_passes().iter().map(|p| p.name.as_str()).collect();
        assert_eq!(layers, ["a", "b"], "in the order the composite reads them");
        assert_eq!(g.map_slots(), 2);
    }

    #[test]
    fn a_malformed_graph_is_an_internal_error_not_a_panic() {
        let t = || vec![target("a", TargetKind::Layer), target("image", TargetKind::Image)];
        let layer = || pass("a", PassKind::View(view(Writes::ColorDepth)), &[], 0);
        let comp = |reads: &[u32]| pass("composite", PassKind::Composite(Compose::Stack), reads, 1);
        let cases = [
            (vec![layer(), comp(&[0, 7])], "does not exist"),
            (vec![layer(), layer(), comp(&[0])], "written twice"),
            (vec![comp(&[0])], "never written"),
            (vec![layer()], "nothing writes"),
            (vec![pass("a", PassKind::View(view(Writes::DepthMap)), &[], 0), comp(&[0])], "cannot write"),
            (vec![pass("a", PassKind::View(view(Writes::ColorDepth)), &[1], 0), comp(&[0])], "cycle"),
        ];
        for (passes, want) in cases {
            let e = PassGraph::new(t(), passes, TargetId(1)).unwrap_err();
            assert!(matches!(&e, Error::Internal(m) if m.contains(want)), "{want}: {e}");
        }
    }

    #[test]
    fn the_camera_frame_is_its_layers_then_the_composite() {
        let views =
            vec![("back".into(), view(Writes::ColorDepth)), ("front".into(), view(Writes::ColorDepth))];
        let g = PassGraph::layers(views, Compose::Stack).unwrap();
        assert_eq!(names(&g), vec![vec!["back", "front"], vec!["composite"]]);
        assert_eq!(g.target(g.output()).kind, TargetKind::Image);
    }
}
