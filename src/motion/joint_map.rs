//! Which source joint drives which cmu_mb bone, per kind of BVH source.

use crate::motion::Bvh;

/// Kinds of BVH source with a known joint map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SourceKind {
    /// CMU motion capture in the cgspeed conversion (31 joints, T-pose, about 0.0564 m a unit).
    Cmu,
    /// `Boxing_Toes.bvh` (21 joints, centimetres; its `LeftShoulder` is the upper arm).
    BoxingToes,
    /// A source whose joint names match the rig's bone names.
    SameNames,
}

/// Target bone name to source joint name, for one kind of source.
#[derive(Debug, Clone, PartialEq)]
pub struct JointMap {
    /// The source kind.
    pub kind: SourceKind,
    /// Pairs `(target bone, source joint)`.
    pub pairs: Vec<(String, String)>,
    /// Licence and provenance of such sources, for reports.
    pub licence: &'static str,
}

const CMU_NAMES: [&str; 29] = [
    "Hips",
    "LHipJoint",
    "LeftUpLeg",
    "LeftLeg",
    "LeftFoot",
    "LeftToeBase",
    "RHipJoint",
    "RightUpLeg",
    "RightLeg",
    "RightFoot",
    "RightToeBase",
    "LowerBack",
    "Spine",
    "Spine1",
    "Neck",
    "Neck1",
    "Head",
    "LeftShoulder",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
    "LeftFingerBase",
    "LThumb",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
    "RightFingerBase",
    "RThumb",
];

const BOXING: [(&str, &str); 21] = [
    ("Hips", "Hips"),
    ("Spine", "Ab"),
    ("Spine1", "Chest"),
    ("Neck", "Neck"),
    ("Head", "Head"),
    ("LeftShoulder", "LeftCollar"),
    ("LeftArm", "LeftShoulder"),
    ("LeftForeArm", "LeftElbow"),
    ("LeftHand", "LeftWrist"),
    ("RightShoulder", "RightCollar"),
    ("RightArm", "RightShoulder"),
    ("RightForeArm", "RightElbow"),
    ("RightHand", "RightWrist"),
    ("LeftUpLeg", "LeftHip"),
    ("LeftLeg", "LeftKnee"),
    ("LeftFoot", "LeftAnkle"),
    ("LeftToeBase", "LeftToes"),
    ("RightUpLeg", "RightHip"),
    ("RightLeg", "RightKnee"),
    ("RightFoot", "RightAnkle"),
    ("RightToeBase", "RightToes"),
];

impl JointMap {
    /// The map for a source kind.
    pub fn of(kind: SourceKind) -> JointMap {
        let pairs = match kind {
            SourceKind::Cmu => CMU_NAMES
                .iter()
                .map(|n| (n.to_string(), n.to_string()))
                .chain([
                    ("LeftHandFinger1".into(), "LFingers".into()),
                    ("RightHandFinger1".into(), "RFingers".into()),
                ])
                .collect(),
            SourceKind::BoxingToes => BOXING
                .iter()
                .map(|(t, s)| (t.to_string(), s.to_string()))
                .collect(),
            SourceKind::SameNames => Vec::new(),
        };
        let licence = match kind {
            SourceKind::Cmu => {
                "CMU Graphics Lab Motion Capture Database (free for research and commercial use): \"The data used in this project was obtained from mocap.cs.cmu.edu.\""
            }
            SourceKind::BoxingToes => {
                "Boxing_Toes.bvh from Debian assimp-testmodels, BSD-3-Clause (see assets/poses/LICENSE-assimp-testmodels.txt); not CMU data"
            }
            SourceKind::SameNames => "unknown source",
        };
        JointMap {
            kind,
            pairs,
            licence,
        }
    }

    /// Recognises the source by its joint names.
    pub fn detect(bvh: &Bvh) -> JointMap {
        let has = |n: &str| bvh.joint(n).is_some();
        if has("LHipJoint") && has("LFingers") {
            JointMap::of(SourceKind::Cmu)
        } else if has("Ab") && has("LeftCollar") && has("LeftElbow") {
            JointMap::of(SourceKind::BoxingToes)
        } else {
            let mut m = JointMap::of(SourceKind::SameNames);
            m.pairs = bvh
                .joints
                .iter()
                .map(|j| (j.name.clone(), j.name.clone()))
                .collect();
            m
        }
    }

    /// Source joint of target bone `bone`.
    pub fn source_of(&self, bone: &str) -> Option<&str> {
        self.pairs
            .iter()
            .find(|(t, _)| t == bone)
            .map(|(_, s)| s.as_str())
    }
}
