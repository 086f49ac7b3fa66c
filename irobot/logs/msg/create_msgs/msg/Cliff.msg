# create_msgs/Cliff (AutonomyLab create_driver, ROS 2 branches), topic "cliff".
std_msgs/Header header

bool is_cliff_left
bool is_cliff_front_left
bool is_cliff_right
bool is_cliff_front_right
