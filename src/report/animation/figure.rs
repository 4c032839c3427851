//! The stick figure of a robot from its kinematic tree alone, so any URDF draws: every joint
//! gives a segment from its parent link's origin to its child link's origin, and the tree is cut
//! into polylines at its branch points. A link whose first collision box reaches beyond its
//! children (a forearm, a head, the torso of a model whose legs hang from it) gets one more segment
//! to the far end of that box. The soles are the feet's sole boxes ([`Feet`], found by the
//! robot's roles), as the face of each box that looks at the camera. [`world_frames`] places all
//! of it in the world for each frame by forward kinematics ([`Robot::forward_kinematics`]).

use super::AnimationFrame;
use crate::model::{Feet, Robot, Workspace};
use nalgebra::{Point3, Vector3};

/// Which colour a part of the figure takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Limb {
    Left,
    Centre,
    Right,
}

impl Limb {
    fn of(name: &str) -> Limb {
        let n = name.to_ascii_lowercase();
        if n.starts_with("left") || n.starts_with("l_") {
            Limb::Left
        } else if n.starts_with("right") || n.starts_with("r_") {
            Limb::Right
        } else {
            Limb::Centre
        }
    }

    pub(super) fn colour(self) -> String {
        crate::report::common::hex(match self {
            Limb::Left => super::LEFT_COLOUR,
            Limb::Centre => super::CENTRE_COLOUR,
            Limb::Right => super::RIGHT_COLOUR,
        })
    }

    pub(super) fn name(self) -> &'static str {
        match self {
            Limb::Left => "left",
            Limb::Centre => "centre",
            Limb::Right => "right",
        }
    }
}

/// A vertex of the figure: a link's origin, or a point fixed in a link (a box end).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Node {
    Origin(usize),
    Tip(usize, Vector3<f64>),
}

/// One polyline of the figure.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Stroke {
    pub(super) limb: Limb,
    nodes: Vec<Node>,
    /// The link of each vertex (`name:tip` for a box end), space-separated.
    pub(super) links: String,
}

/// The sole outline of one foot: four corners in the foot link's frame, per view.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Sole {
    pub(super) limb: Limb,
    link: usize,
    /// Corners of the box face seen in the side view, then in the front view.
    faces: [[Vector3<f64>; 4]; 2],
}

fn children(robot: &Robot) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::new(); robot.links().len()];
    for (i, l) in robot.links().iter().enumerate() {
        if let Some(p) = l.parent {
            out[p].push(i);
        }
    }
    out
}

/// The far end of `link`'s first collision box along its longest edge, in the link frame, if the
/// box is off the link origin and that end is not at one of the link's children.
fn tip(robot: &Robot, link: usize, kids: &[usize]) -> Option<Vector3<f64>> {
    let b = robot.links()[link].boxes.first()?;
    let j = b.size.imax();
    let axis = b.origin.rot.column(j).into_owned();
    let along = axis.dot(&b.origin.pos);
    if along.abs() < 1e-6 {
        return None;
    }
    let end = b.origin.pos + axis * (along.signum() * 0.5 * b.size[j]);
    let near_child = kids.iter().any(|&c| {
        let at = robot.links()[c].joint.as_ref().map(|jt| jt.origin.pos);
        at.is_some_and(|p| (p - end).norm() < 0.25 * b.size[j])
    });
    (!near_child).then_some(end)
}

/// The figure's polylines: the tree cut at its branch points, one more segment to the end of the
/// box of each link whose box reaches beyond its children (except the feet, drawn as soles).
fn strokes(robot: &Robot, feet: &[usize]) -> Vec<Stroke> {
    let kids = children(robot);
    let tip_of = |i: usize| {
        if feet.contains(&i) {
            None
        } else {
            tip(robot, i, &kids[i])
        }
    };
    let mut out = Vec::new();
    let mut todo: Vec<(usize, usize)> = Vec::new();
    if !robot.links().is_empty() {
        if !kids[0].is_empty()
            && let Some(t) = tip_of(0)
        {
            out.push(stroke(robot, vec![Node::Origin(0), Node::Tip(0, t)]));
        }
        todo.extend(kids[0].iter().rev().map(|&c| (0, c)));
    }
    while let Some((from, first)) = todo.pop() {
        let mut nodes = vec![Node::Origin(from), Node::Origin(first)];
        let mut at = first;
        while let [only] = kids[at][..] {
            at = only;
            nodes.push(Node::Origin(at));
        }
        if let Some(t) = tip_of(at) {
            if kids[at].is_empty() {
                nodes.push(Node::Tip(at, t));
            } else {
                out.push(stroke(robot, vec![Node::Origin(at), Node::Tip(at, t)]));
            }
        }
        out.push(stroke(robot, nodes));
        todo.extend(kids[at].iter().rev().map(|&c| (at, c)));
    }
    out
}

/// A polyline through `nodes`, coloured by the side of its last link.
fn stroke(robot: &Robot, nodes: Vec<Node>) -> Stroke {
    let name = |n: &Node| match *n {
        Node::Origin(l) => robot.links()[l].name.clone(),
        Node::Tip(l, _) => format!("{}:tip", robot.links()[l].name),
    };
    let last = match nodes.last() {
        Some(Node::Origin(l) | Node::Tip(l, _)) => robot.links()[*l].name.as_str(),
        None => "",
    };
    Stroke {
        limb: Limb::of(last),
        links: nodes.iter().map(name).collect::<Vec<_>>().join(" "),
        nodes,
    }
}

/// The face of a foot's box that each view looks at, chosen at the first frame's pose.
fn soles(robot: &Robot, feet: &Feet, ws: &Workspace) -> Vec<Sole> {
    feet.feet
        .iter()
        .map(|f| {
            let b = &f.sole_box;
            let rot = ws.link_placement(f.foot).rot * b.origin.rot;
            let h = b.size * 0.5;
            let face = |world_axis: usize| {
                let j = (0..3)
                    .max_by(|&a, &c| {
                        rot[(world_axis, a)]
                            .abs()
                            .total_cmp(&rot[(world_axis, c)].abs())
                    })
                    .unwrap_or(world_axis);
                let (u, v) = ((j + 1) % 3, (j + 2) % 3);
                [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(su, sv)| {
                    let mut c = Vector3::zeros();
                    c[j] = h[j];
                    c[u] = su * h[u];
                    c[v] = sv * h[v];
                    b.origin.rot * c + b.origin.pos
                })
            };
            Sole {
                limb: Limb::of(&robot.links()[f.foot].name),
                link: f.foot,
                faces: [face(1), face(0)],
            }
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Frames in world coordinates

/// One frame's drawn points in the world, m.
pub(super) struct WorldFrame {
    pub(super) strokes: Vec<Vec<Point3<f64>>>,
    /// Per sole: side-view face, front-view face.
    pub(super) soles: Vec<[[Point3<f64>; 4]; 2]>,
    pub(super) zmp: [f64; 2],
    pub(super) com: Point3<f64>,
}

pub(super) fn world_frames(
    robot: &Robot,
    feet: Option<&Feet>,
    frames: &[AnimationFrame],
) -> (Vec<Stroke>, Vec<Sole>, Vec<WorldFrame>) {
    let mut ws = robot.workspace();
    let mut q = vec![0.0; robot.dof()];
    let mut pose = |ws: &mut Workspace, f: &AnimationFrame| {
        q.iter_mut().for_each(|v| *v = 0.0);
        q.iter_mut().zip(&f.q).for_each(|(a, b)| *a = *b);
        robot.forward_kinematics(ws, &f.base, &q);
    };
    let foot_links: Vec<usize> = feet
        .iter()
        .flat_map(|f| f.feet.iter().map(|x| x.foot))
        .collect();
    let figure = strokes(robot, &foot_links);
    let sole_faces = match (feet, frames.first()) {
        (Some(feet), Some(f0)) => {
            pose(&mut ws, f0);
            soles(robot, feet, &ws)
        }
        _ => Vec::new(),
    };
    let out = frames
        .iter()
        .map(|f| {
            pose(&mut ws, f);
            let at = |n: &Node| match *n {
                Node::Origin(l) => Point3::from(ws.link_placement(l).pos),
                Node::Tip(l, v) => ws.link_placement(l).transform_point(&Point3::from(v)),
            };
            let on = |l: usize, c: &[Vector3<f64>; 4]| {
                c.map(|v| ws.link_placement(l).transform_point(&Point3::from(v)))
            };
            WorldFrame {
                strokes: figure
                    .iter()
                    .map(|s| s.nodes.iter().map(at).collect())
                    .collect(),
                soles: sole_faces
                    .iter()
                    .map(|s| [on(s.link, &s.faces[0]), on(s.link, &s.faces[1])])
                    .collect(),
                zmp: f.zmp,
                com: Point3::from(f.com),
            }
        })
        .collect();
    (figure, sole_faces, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(file: &str) -> Robot {
        Robot::from_urdf_file(format!("{}/urdf/{file}", env!("CARGO_MANIFEST_DIR"))).unwrap()
    }

    #[test]
    fn every_link_is_a_vertex_of_the_figure() {
        for file in ["robo_erectus.urdf", "re_sagittal7.urdf"] {
            let r = robot(file);
            let figure = strokes(&r, &[]);
            for i in 0..r.links().len() {
                assert!(
                    figure.iter().any(|s| s.nodes.contains(&Node::Origin(i))),
                    "{file}: link {} is not drawn",
                    r.links()[i].name
                );
            }
        }
    }

    #[test]
    fn leaves_and_a_root_torso_get_their_box_ends() {
        let r = robot("robo_erectus.urdf");
        let tips: Vec<String> = strokes(&r, &[])
            .iter()
            .flat_map(|s| s.nodes.clone())
            .filter_map(|n| match n {
                Node::Tip(l, _) => Some(r.links()[l].name.clone()),
                Node::Origin(_) => None,
            })
            .collect();
        for leaf in ["left_forearm", "right_forearm", "head"] {
            assert!(tips.iter().any(|t| t == leaf), "no tip on {leaf}: {tips:?}");
        }
        assert!(
            !tips.iter().any(|t| t == "pelvis" || t == "torso"),
            "{tips:?}"
        );
        let r7 = robot("re_sagittal7.urdf");
        let figure = strokes(&r7, &[]);
        let torso = r7.link_index("torso").unwrap();
        assert!(
            figure.iter().any(|s| s
                .nodes
                .iter()
                .any(|n| matches!(n, Node::Tip(l, _) if *l == torso))),
            "the sagittal model's torso is not drawn upwards"
        );
    }
}
