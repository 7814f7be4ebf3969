# Alerting rules for a prefleet fleet (Prometheus rule file; `prometheus.yml` here loads it).
# Every metric is one the services serve (tests/deploy/test_alerts.py checks the names, and
# `promtool test rules tests/deploy/alerts_test.yml` checks when each alert fires).
groups:
  - name: prefleet
    rules:
      - alert: PrefleetTargetDown
        expr: up{job=~"prefleet-.*"} == 0
        for: 1m
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.job }} at {{ $labels.instance }} has not answered a scrape for 1 min"
          description: >-
            The process is down or its metrics port is unreachable. Under `prefleet up` a child that
            keeps dying stops the whole fleet after 5 restarts within 60 s; see its log in
            <data-dir>/logs/.

      - alert: PrefleetNoPlannerWorkers
        expr: max by (job, instance) (prefleet_planner_workers_live) == 0
        for: 1m
        labels:
          severity: critical
        annotations:
          summary: "the learner at {{ $labels.instance }} sees no planner worker"
          description: >-
            No session can pose a query and no robot can be re-planned: start a planner worker
            (`prefleet planner --worker-id ...`) or check that the workers reach the router.

      - alert: PrefleetRobotsOnAnOldSpec
        expr: max by (job, instance) (prefleet_learner_replans_waiting) > 0
        for: 5m
        labels:
          severity: warning
        annotations:
          summary: "{{ $value }} robot re-plans have waited 5 min for a planner"
          description: >-
            A new spec version was written but its robots still drive paths of an older one; the
            learner retries every 30 s at most. Check the planner workers.

      - alert: PrefleetInternalErrors
        expr: sum by (job, service, op) (increase(prefleet_requests_total{outcome=~"internal|5[0-9][0-9]",outcome!="503"}[10m])) > 0
        labels:
          severity: warning
        annotations:
          summary: "{{ $labels.service }} failed {{ $labels.op }} with an internal error"
          description: >-
            A request failed on a fault of the service, not of its input; the service's log has the
            traceback (`... failed`).

      - alert: PrefleetUnavailable
        expr: >-
          sum by (job, service) (rate(prefleet_requests_total{outcome=~"unavailable|503"}[5m]))
          / sum by (job, service) (rate(prefleet_requests_total[5m])) > 0.05
        for: 10m
        labels:
          severity: warning
        annotations:
          summary: "{{ $labels.service }} answered more than 5 % of its requests with unavailable for 10 min"
          description: >-
            A service it depends on (spec_store, the learner, the planner workers) does not answer in
            time. The gateway's /ready says which.

      - alert: PrefleetSlowAnswers
        expr: >-
          histogram_quantile(0.95, sum by (job, le) (rate(prefleet_request_seconds_bucket{service="gateway",op="POST /sessions/{session_id}/answers"}[10m]))) > 1
        for: 10m
        labels:
          severity: warning
        annotations:
          summary: "operators wait more than 1 s for the next query (p95 over 10 min)"
          description: >-
            The p95 of an answer, HTTP in to next query out, is above 1 s. Add planner workers or
            check the queue depths.

      - alert: PrefleetQueueBacklog
        expr: max by (job, instance, service) (prefleet_queue_depth) > 8
        for: 5m
        labels:
          severity: warning
        annotations:
          summary: "{{ $labels.service }} at {{ $labels.instance }} has had over 8 requests waiting for 5 min"
          description: >-
            Every worker thread is busy (`--threads`); requests wait and may time out.

      - alert: PrefleetPlannerWorkersFailing
        expr: sum by (job, instance) (increase(prefleet_pool_resent_total[15m])) > 10
        labels:
          severity: warning
        annotations:
          summary: "more than 10 planning chunks were re-sent in 15 min"
          description: >-
            Planner workers disappear mid-request (crashes, restarts, lost links); the work is done
            by the others, but slower. See the planner workers' logs.
