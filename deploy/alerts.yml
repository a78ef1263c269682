# Prometheus alert rules for mocastd (loaded by deploy/prometheus.yml).
# Labels of the series: stream, tier (the target in bit/s), group (a joint
# group, or "all" for the whole skeleton).
# Check: promtool check rules deploy/alerts.yml
# Unit tests: promtool test rules deploy/alerts_test.yml
groups:
  - name: mocast
    rules:
      # VPSNR (the visual quality of chapter 6) of a tier's whole skeleton
      # under 15 dB for a minute: what its subscribers see is visibly wrong
      # (the default 1 kbit/s tier sits near 19 dB on the bundled CMU clip).
      # Raise the threshold to your ladder's expectations.
      - alert: MocastTierVpsnrLow
        expr: mocast_vpsnr_decibels{group="all"} < 15
        for: 1m
        labels:
          severity: warning
        annotations:
          summary: "Stream {{ $labels.stream }}, tier {{ $labels.tier }} bit/s: VPSNR {{ $value | printf \"%.1f\" }} dB"
          description: "The tier's VPSNR over its quality window has been under 15 dB for 1 minute."

      # The tier's encoder cannot meet its target (below what the coarsest
      # quantizer spends or above what the finest does).
      - alert: MocastTierTargetOutOfReach
        expr: mocast_tier_target_out_of_reach == 1
        for: 1m
        labels:
          severity: warning
        annotations:
          summary: "Stream {{ $labels.stream }}, tier {{ $labels.tier }} bit/s: target out of reach"
          description: "The rate promise of this tier does not hold; see the measured rate against the target on the dashboard."

      # Slow subscribers skipping frames, minute after minute.
      - alert: MocastSkipsRising
        expr: increase(mocast_frames_skipped_total[5m]) > 0
        for: 2m
        labels:
          severity: warning
        annotations:
          summary: "Stream {{ $labels.stream }}, tier {{ $labels.tier }} bit/s: subscribers skip frames"
          description: "{{ $value | printf \"%.0f\" }} frames skipped in the last 5 minutes: a subscriber reads slower than the stream."

      # A stream that was published in the last 15 minutes and is gone now
      # (its publisher ended or broke off).
      - alert: MocastStreamGone
        expr: max_over_time(mocast_frames_ingested_total[15m]) unless mocast_frames_ingested_total
        labels:
          severity: info
        annotations:
          summary: "Stream {{ $labels.stream }} is gone"
          description: "The stream had a publisher within the last 15 minutes and has none now."

      # The metrics endpoint does not answer: mocastd is down or unreachable.
      - alert: MocastDown
        expr: up{job="mocastd"} == 0
        for: 1m
        labels:
          severity: critical
        annotations:
          summary: "mocastd at {{ $labels.instance }} does not answer"
          description: "Prometheus has failed to scrape mocastd's /metrics for 1 minute."
