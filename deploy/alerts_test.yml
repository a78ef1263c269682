# Unit tests of deploy/alerts.yml: promtool test rules deploy/alerts_test.yml
rule_files:
  - alerts.yml
evaluation_interval: 15s

tests:
  # VPSNR: only the whole skeleton ("all") of a tier counts, after 1 minute.
  - interval: 15s
    input_series:
      - series: 'mocast_vpsnr_decibels{stream="walk",tier="1000",group="all"}'
        values: '12x10'
      - series: 'mocast_vpsnr_decibels{stream="walk",tier="1000",group="left_hand"}'
        values: '5x10'
      - series: 'mocast_vpsnr_decibels{stream="walk",tier="16000",group="all"}'
        values: '45x10'
    alert_rule_test:
      - eval_time: 30s
        alertname: MocastTierVpsnrLow
        exp_alerts: []
      - eval_time: 2m
        alertname: MocastTierVpsnrLow
        exp_alerts:
          - exp_labels:
              severity: warning
              stream: walk
              tier: "1000"
              group: all
            exp_annotations:
              summary: "Stream walk, tier 1000 bit/s: VPSNR 12.0 dB"
              description: "The tier's VPSNR over its quality window has been under 15 dB for 1 minute."

  # A VPSNR that recovers within the minute does not fire.
  - interval: 15s
    input_series:
      - series: 'mocast_vpsnr_decibels{stream="walk",tier="4000",group="all"}'
        values: '10 10 10 30 30 30 30 30 30 30'
    alert_rule_test:
      - eval_time: 2m
        alertname: MocastTierVpsnrLow
        exp_alerts: []

  - interval: 15s
    input_series:
      - series: 'mocast_tier_target_out_of_reach{stream="walk",tier="1"}'
        values: '0 0 1 1 1 1 1 1 1 1'
      - series: 'mocast_tier_target_out_of_reach{stream="walk",tier="4000"}'
        values: '0x10'
    alert_rule_test:
      - eval_time: 1m
        alertname: MocastTierTargetOutOfReach
        exp_alerts: []
      - eval_time: 2m
        alertname: MocastTierTargetOutOfReach
        exp_alerts:
          - exp_labels:
              severity: warning
              stream: walk
              tier: "1"
            exp_annotations:
              summary: "Stream walk, tier 1 bit/s: target out of reach"
              description: "The rate promise of this tier does not hold; see the measured rate against the target on the dashboard."

  # Skips: a counter that keeps growing fires, a flat one does not.
  - interval: 15s
    input_series:
      - series: 'mocast_frames_skipped_total{stream="walk",tier="4000"}'
        values: '0+30x40'
      - series: 'mocast_frames_skipped_total{stream="walk",tier="16000"}'
        values: '7x40'
    alert_rule_test:
      - eval_time: 1m
        alertname: MocastSkipsRising
        exp_alerts: []
      - eval_time: 6m
        alertname: MocastSkipsRising
        exp_alerts:
          - exp_labels:
              severity: warning
              stream: walk
              tier: "4000"
            exp_annotations:
              summary: "Stream walk, tier 4000 bit/s: subscribers skip frames"
              description: "600 frames skipped in the last 5 minutes: a subscriber reads slower than the stream."

  # A stream whose series ends (its samples stop for good) is reported gone
  # once it drops out of the instant vector, and no longer after 15 minutes;
  # a stream still published is not.
  - interval: 1m
    input_series:
      - series: 'mocast_frames_ingested_total{stream="walk"}'
        values: '0+1800x4 stale'
      - series: 'mocast_frames_ingested_total{stream="dance"}'
        values: '0+1800x30'
    alert_rule_test:
      - eval_time: 3m
        alertname: MocastStreamGone
        exp_alerts: []
      - eval_time: 6m
        alertname: MocastStreamGone
        exp_alerts:
          - exp_labels:
              severity: info
              stream: walk
            exp_annotations:
              summary: "Stream walk is gone"
              description: "The stream had a publisher within the last 15 minutes and has none now."
      - eval_time: 25m
        alertname: MocastStreamGone
        exp_alerts: []

  - interval: 15s
    input_series:
      - series: 'up{job="mocastd",instance="mocastd:9464"}'
        values: '1 1 0 0 0 0 0 0 0 0'
      - series: 'up{job="other",instance="other:80"}'
        values: '0x10'
    alert_rule_test:
      - eval_time: 30s
        alertname: MocastDown
        exp_alerts: []
      - eval_time: 2m
        alertname: MocastDown
        exp_alerts:
          - exp_labels:
              severity: critical
              job: mocastd
              instance: "mocastd:9464"
            exp_annotations:
              summary: "mocastd at mocastd:9464 does not answer"
              description: "Prometheus has failed to scrape mocastd's /metrics for 1 minute."
