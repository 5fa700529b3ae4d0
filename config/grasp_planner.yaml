# Default parameters of the grasp_planner node (grasp_planner_ros).
# Load with: ros2 run grasp_planner_ros grasp_planner --ros-args --params-file <this file>
# The node also reads this file by itself at start-up when it is installed (share/) or in a
# source checkout; command-line --params-file and -p values still win.
# Every value here must equal the built-in default of grasp_planner_ros/ros/params.py, the
# one place the parameters, their types and ranges are declared (test/test_params.py).
# Doubles are written with a decimal point: rclpy refuses an integer for a double.
# '/**' matches the node under any name or namespace.
/**:
  ros__parameters:
    # Number of fingers: 2 (maximum chord, planar shapes) or 3 (triangle / prism).
    fingers: 3
    # Coulomb friction coefficient mu at the contacts, dimensionless, >= 0.
    friction_coefficient: 0.5
    # Finger-force norm of the quality measures: 'l1' (sum) or 'linf' (largest force).
    force_norm: l1
    # Optimality criterion: 'circumscribed' (Criterion 1) or 'inscribed' (section 5.1,
    # largest inscribed equilateral triangle or prism; needs fingers 3).
    criterion: circumscribed
    # Hand limits (issue 15), input units (metres).  Two fingers: the jaw opening range
    # (0.0 and .inf = no limit).  Three fingers: the longest fingertip distance (.inf = none).
    min_opening: 0.0
    max_opening: .inf
    max_span: .inf
    # Plane a x + b y + c z + d = 0 under the object, in the input's header frame, the
    # object on its positive side: [a, b, c, d], or [] for none.  Every contact keeps
    # clearance (metres) above it; clearance > 0 needs a plane.
    support_plane: []
    clearance: 0.0
    # Soft-finger torsional friction of a parallel jaw on a solid (metres: torque per
    # unit normal force), >= 0.
    torsional_friction: 0.0
    # Preferred approach direction of a parallel jaw, header frame: top-down by default.
    approach: [0.0, 0.0, -1.0]
    # Ranked distinct grasps published on grasp_candidates, best first (1 to 1000).
    candidates: 1
    # Frame of shape_msgs/Mesh and SolidPrimitive inputs (they carry no header).
    mesh_frame_id: base_link
    # Mesh file or builtin:NAME planned by the ~/plan service when set; '' = none.
    mesh_file: ''
    # Inputs with more vertices than this are rejected with a warning (3 to 100000000).
    max_vertices: 200000
    # Out-of-plane distance allowed for polygon points, relative to the polygon radius
    # (dimensionless, 0 to 0.5).
    planarity_tolerance: 1.0e-06
    # Remove statistical outliers (flying pixels) from object_cloud before planning.
    cloud_outlier_filter: true
    # Neighbours of the outlier filter (1 to 1000 points).
    cloud_outlier_neighbours: 8
    # Standard-deviation ratio of the outlier filter (finite, > 0); smaller removes more.
    cloud_outlier_std_ratio: 3.0
    # Publish RViz markers on grasp_markers.
    publish_markers: true
    # Marker size in metres (0 to 1000); 0.0 sizes the markers from the grasp.
    marker_scale: 0.0
    # Input QoS reliability (read-only): 'reliable' matches reliable publishers only,
    # 'best_effort' matches both (camera drivers publish best effort).
    input_reliability: reliable
    # Depth of the keep-last input subscriptions (1 to 1000; read-only at run time).
    input_queue_depth: 10
    # Depth of the latched outputs (1 to 1000; read-only): 1 latches the latest grasp only.
    output_queue_depth: 1
