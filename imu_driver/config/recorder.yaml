# generated from imu_driver.bags.recorder.RecorderParams; do not edit by hand
/**:
  ros__parameters:
    # bag directory to create ('' = ./out/record_<UTC time>); any; read-only
    output: ""
    # comma-separated topics to record (relative names resolve in the node's namespace); any; read-only
    topics: "imu/data_raw,imu/mag,imu/temperature,ptu/orientation,ptu/rpy,bench/temperature"
    # comma-separated topic:type for topics the recorder cannot guess, e.g. 'a/b:std_msgs/msg/Float64'; any; read-only
    topic_types: ""
    # bag log time: receive time on the node's ROS clock (as ros2 bag record; sim time under use_sim_time) or the message header stamp; one of 'receive', 'header'; read-only
    stamp_source: "receive"
    # bag publish time: the middleware's source timestamp (the publisher's system clock, as rosbag2; the log time for a message without one, counted) or the log time; one of 'middleware', 'log'; read-only
    publish_time: "middleware"
    # write the pending chunk to disk at least this often (wall) [s]; [0, 3600]
    flush_period_s: 0.5
    # subscription queue depth; [1, 1e+06]; read-only
    queue_depth: 5000
    # replace an existing bag directory; any; read-only
    overwrite: false
    # MCAP chunk compression; one of 'none', 'zstd'; read-only
    compression: "none"
    # start a new bag file after this many bytes (0 = no split; rosbag2 --max-bag-size) [B]; [0, 4.61169e+18]; read-only
    split_bytes: 0
    # start a new bag file after this much log time (0 = no split; rosbag2 --max-bag-duration) [s]; [0, 1e+09]; read-only
    split_duration_s: 0.0
    # switch use_sim_time on when /clock is published (one clock for log times); any; read-only
    auto_sim_time: true
