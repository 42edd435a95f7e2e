# A batch of samples: a burst from one sensor, or the mapper's whole training set.
std_msgs/Header header  # stamp: time the batch was assembled; frame_id: map frame of all samples

Sample[] samples        # the samples, in the order they were taken
