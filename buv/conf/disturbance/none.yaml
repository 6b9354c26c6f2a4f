# @package env.disturbance
state: {enabled: false}
control: {enabled: false}
push: {enabled: false}
