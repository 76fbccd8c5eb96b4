# The legs' sensors and drives of config/scenarios/machine.yaml (its sources are there), for any scenario:
# encoders of 1 um, 0.5 um of noise, rates by difference low-passed at 500 Hz, a sample's delay each way and drives
# of 200 Hz bandwidth.
#   scripts/run.sh --scenario identification --controller pd --params-file examples/identification/machine.yaml \
#                  --params-file examples/identification/sensors.yaml
/**/plant:
  ros__parameters:
    sensors:
      resolution: 1.0e-06
      noise: 5.0e-07
      rate: difference
      rate_filter: 500.0
      delay: 1
    actuators:
      delay: 1
      bandwidth: 200.0
