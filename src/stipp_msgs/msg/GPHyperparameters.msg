# Hyperparameters of the separable spatiotemporal GP k = outputscale * k_s(s, s') * k_t(t, t').
std_msgs/Header header              # stamp: when these were set or fitted

string spatial_kernel               # "matern" or "rbf"
float64 spatial_nu                  # Matern smoothness nu: 0.5, 1.5 or 2.5 [-]; ignored for rbf
string temporal_kernel              # "rbf", "matern" or "none" (purely spatial model, IIG baseline)
float64 temporal_nu                 # Matern smoothness for the temporal kernel [-]; ignored for rbf
float64 spatial_lengthscale         # l_s [map units]
float64 temporal_lengthscale        # l_t [s of survey time]
float64 outputscale                 # sigma^2, prior variance [field units^2]
float64 noise_variance              # sigma_n^2, observation noise variance [field units^2]
