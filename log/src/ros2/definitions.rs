//! The `ros2msg` definitions of [`super::msgs`], as rosbag2 stores them in an MCAP schema: the
//! type's own `.msg` text, then each type it depends on, once, after a line of 80 `=` and
//! `MSG: package/Type`. Every field type is written with its package, so a reader needs no
//! rule for names relative to a package.
//!
//! The texts are those of ROS 2's `common_interfaces` and `rcl_interfaces` with their comments
//! and default values left out (neither changes the encoding), and Furrow's own
//! `furrow_msgs/msg/TrackingError` from the package shipped in `log/ros2/furrow_msgs`.

/// A ROS 2 message type: its full name (`nav_msgs/msg/Odometry`), its definition and the
/// types its fields use.
#[derive(Debug)]
pub struct RosType {
    pub name: &'static str,
    text: &'static str,
    uses: &'static [&'static RosType],
}

impl RosType {
    /// The MCAP schema's data (encoding `ros2msg`): this definition and every dependency's.
    pub fn schema(&'static self) -> String {
        fn visit(t: &'static RosType, order: &mut Vec<&'static RosType>) {
            for &u in t.uses {
                if !order.iter().any(|o| std::ptr::eq(*o, u)) {
                    order.push(u);
                    visit(u, order);
                }
            }
        }
        let mut order = Vec::new();
        visit(self, &mut order);
        let mut out = String::from(self.text.trim_end());
        out.push('\n');
        for t in order {
            out.push_str(SEPARATOR);
            out.push_str("MSG: ");
            out.push_str(&t.name.replacen("/msg/", "/", 1));
            out.push('\n');
            out.push_str(t.text.trim_end());
            out.push('\n');
        }
        out
    }
}

/// The line rosbag2 puts between concatenated definitions.
const SEPARATOR: &str =
    "================================================================================\n";

pub static TIME: RosType = RosType {
    name: "builtin_interfaces/msg/Time",
    text: "int32 sec\nuint32 nanosec\n",
    uses: &[],
};

pub static HEADER: RosType = RosType {
    name: "std_msgs/msg/Header",
    text: "builtin_interfaces/Time stamp\nstring frame_id\n",
    uses: &[&TIME],
};

pub static VECTOR3: RosType = RosType {
    name: "geometry_msgs/msg/Vector3",
    text: "float64 x\nfloat64 y\nfloat64 z\n",
    uses: &[],
};

pub static POINT: RosType = RosType {
    name: "geometry_msgs/msg/Point",
    text: "float64 x\nfloat64 y\nfloat64 z\n",
    uses: &[],
};

pub static QUATERNION: RosType = RosType {
    name: "geometry_msgs/msg/Quaternion",
    text: "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
    uses: &[],
};

pub static POSE: RosType = RosType {
    name: "geometry_msgs/msg/Pose",
    text: "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
    uses: &[&POINT, &QUATERNION],
};

pub static POSE_WITH_COVARIANCE: RosType = RosType {
    name: "geometry_msgs/msg/PoseWithCovariance",
    text: "geometry_msgs/Pose pose\nfloat64[36] covariance\n",
    uses: &[&POSE],
};

pub static TWIST: RosType = RosType {
    name: "geometry_msgs/msg/Twist",
    text: "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n",
    uses: &[&VECTOR3],
};

pub static TWIST_WITH_COVARIANCE: RosType = RosType {
    name: "geometry_msgs/msg/TwistWithCovariance",
    text: "geometry_msgs/Twist twist\nfloat64[36] covariance\n",
    uses: &[&TWIST],
};

pub static ODOMETRY: RosType = RosType {
    name: "nav_msgs/msg/Odometry",
    text: "std_msgs/Header header\nstring child_frame_id\n\
           geometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
    uses: &[&HEADER, &POSE_WITH_COVARIANCE, &TWIST_WITH_COVARIANCE],
};

pub static NAV_SAT_STATUS: RosType = RosType {
    name: "sensor_msgs/msg/NavSatStatus",
    text: "int8 STATUS_NO_FIX=-1\nint8 STATUS_FIX=0\nint8 STATUS_SBAS_FIX=1\n\
           int8 STATUS_GBAS_FIX=2\nint8 status\n\
           uint16 SERVICE_GPS=1\nuint16 SERVICE_GLONASS=2\nuint16 SERVICE_COMPASS=4\n\
           uint16 SERVICE_GALILEO=8\nuint16 service\n",
    uses: &[],
};

pub static NAV_SAT_FIX: RosType = RosType {
    name: "sensor_msgs/msg/NavSatFix",
    text: "std_msgs/Header header\nsensor_msgs/NavSatStatus status\n\
           float64 latitude\nfloat64 longitude\nfloat64 altitude\n\
           float64[9] position_covariance\n\
           uint8 COVARIANCE_TYPE_UNKNOWN=0\nuint8 COVARIANCE_TYPE_APPROXIMATED=1\n\
           uint8 COVARIANCE_TYPE_DIAGONAL_KNOWN=2\nuint8 COVARIANCE_TYPE_KNOWN=3\n\
           uint8 position_covariance_type\n",
    uses: &[&HEADER, &NAV_SAT_STATUS],
};

pub static TRANSFORM: RosType = RosType {
    name: "geometry_msgs/msg/Transform",
    text: "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
    uses: &[&VECTOR3, &QUATERNION],
};

pub static TRANSFORM_STAMPED: RosType = RosType {
    name: "geometry_msgs/msg/TransformStamped",
    text: "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
    uses: &[&HEADER, &TRANSFORM],
};

pub static TF_MESSAGE: RosType = RosType {
    name: "tf2_msgs/msg/TFMessage",
    text: "geometry_msgs/TransformStamped[] transforms\n",
    uses: &[&TRANSFORM_STAMPED],
};

pub static TRACKING_ERROR: RosType = RosType {
    name: "furrow_msgs/msg/TrackingError",
    text: include_str!("../../ros2/furrow_msgs/msg/TrackingError.msg"),
    uses: &[&HEADER],
};
