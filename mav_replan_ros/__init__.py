"""mav_replan_ros: onboard trajectory replanning for a Mars ascent vehicle after a thrust drop.

The numerical core (``mav_replan_ros.core``) is pure numpy/scipy and imports no ROS.
"""

__version__ = "0.1.0"
