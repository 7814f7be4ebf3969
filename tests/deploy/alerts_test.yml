# `promtool test rules` cases for deploy/prometheus-alerts.yml (run by tests/deploy/test_alerts.py).
rule_files:
  - ../../deploy/prometheus-alerts.yml

evaluation_interval: 1m

tests:
  # A learner that loses its last planner worker: no alert for the first minute, then critical.
  # A spec_store scrape that fails for one minute only stays quiet.
  - interval: 1m
    input_series:
      - series: 'prefleet_planner_workers_live{job="prefleet-learner",instance="h:9104"}'
        values: "2 2 0 0 0 0"
      - series: 'up{job="prefleet-spec-store",instance="h:9101"}'
        values: "1 0 0 1 1 1"
      - series: 'up{job="prefleet-gateway",instance="h:8080"}'
        values: "1 1 0 0 0 0"
    alert_rule_test:
      - eval_time: 2m
        alertname: PrefleetNoPlannerWorkers
        exp_alerts: []
      - eval_time: 3m
        alertname: PrefleetNoPlannerWorkers
        exp_alerts:
          - exp_labels: {severity: critical, job: prefleet-learner, instance: "h:9104"}
            exp_annotations:
              summary: "the learner at h:9104 sees no planner worker"
              description: >-
                No session can pose a query and no robot can be re-planned: start a planner worker
                (`prefleet planner --worker-id ...`) or check that the workers reach the router.
      - eval_time: 5m
        alertname: PrefleetTargetDown
        exp_alerts:
          - exp_labels: {severity: critical, job: prefleet-gateway, instance: "h:8080"}
            exp_annotations:
              summary: "prefleet-gateway at h:8080 has not answered a scrape for 1 min"
              description: >-
                The process is down or its metrics port is unreachable. Under `prefleet up` a child that
                keeps dying stops the whole fleet after 5 restarts within 60 s; see its log in
                <data-dir>/logs/.

  # Re-plans waiting: a 2-minute outage of the planners is not an alert, a 6-minute one is.
  - interval: 1m
    input_series:
      - series: 'prefleet_learner_replans_waiting{job="prefleet-learner",instance="h:9104"}'
        values: "0 3 3 0 0 3 3 3 3 3 3 3"
    alert_rule_test:
      - eval_time: 3m
        alertname: PrefleetRobotsOnAnOldSpec
        exp_alerts: []
      - eval_time: 9m
        alertname: PrefleetRobotsOnAnOldSpec
        exp_alerts: []
      - eval_time: 10m
        alertname: PrefleetRobotsOnAnOldSpec
        exp_alerts:
          - exp_labels: {severity: warning, job: prefleet-learner, instance: "h:9104"}
            exp_annotations:
              summary: "3 robot re-plans have waited 5 min for a planner"
              description: >-
                A new spec version was written but its robots still drive paths of an older one; the
                learner retries every 30 s at most. Check the planner workers.

  # Errors: refused input (422, invalid_input) and the unavailable share under 5 % raise nothing;
  # one internal error does, and 10 % unavailable for 10 min does.
  - interval: 1m
    input_series:
      - series: 'prefleet_requests_total{job="prefleet-gateway",service="gateway",op="POST /sessions",outcome="201"}'
        values: "0+60x30"
      - series: 'prefleet_requests_total{job="prefleet-gateway",service="gateway",op="POST /sessions",outcome="422"}'
        values: "0+30x30"
      - series: 'prefleet_requests_total{job="prefleet-learner",service="learner",op="answer",outcome="invalid_input"}'
        values: "0+5x30"
      - series: 'prefleet_requests_total{job="prefleet-gateway",service="gateway",op="POST /plan",outcome="503"}'
        values: "0+2x10 20+10x20"
      - series: 'prefleet_requests_total{job="prefleet-learner",service="learner",op="answer",outcome="internal"}'
        values: "0x20 1 1 1 1 1 1 1 1 1 1"
    alert_rule_test:
      - eval_time: 12m
        alertname: PrefleetInternalErrors
        exp_alerts: []
      - eval_time: 12m
        alertname: PrefleetUnavailable
        exp_alerts: []
      - eval_time: 22m
        alertname: PrefleetInternalErrors
        exp_alerts:
          - exp_labels: {severity: warning, job: prefleet-learner, service: learner, op: answer}
            exp_annotations:
              summary: "learner failed answer with an internal error"
              description: >-
                A request failed on a fault of the service, not of its input; the service's log has the
                traceback (`... failed`).
      - eval_time: 25m
        alertname: PrefleetUnavailable
        exp_alerts:
          - exp_labels: {severity: warning, job: prefleet-gateway, service: gateway}
            exp_annotations:
              summary: "gateway answered more than 5 % of its requests with unavailable for 10 min"
              description: >-
                A service it depends on (spec_store, the learner, the planner workers) does not answer in
                time. The gateway's /ready says which.

  # Answers: p95 at 0.3 s is fine; once most answers take 1-2.5 s, the alert fires after 10 min.
  - interval: 1m
    input_series:
      - series: 'prefleet_request_seconds_bucket{job="prefleet-gateway",service="gateway",op="POST /sessions/{session_id}/answers",le="0.5"}'
        values: "0+10x10 100+0x20"
      - series: 'prefleet_request_seconds_bucket{job="prefleet-gateway",service="gateway",op="POST /sessions/{session_id}/answers",le="1.0"}'
        values: "0+10x10 100+1x20"
      - series: 'prefleet_request_seconds_bucket{job="prefleet-gateway",service="gateway",op="POST /sessions/{session_id}/answers",le="2.5"}'
        values: "0+10x10 100+10x20"
      - series: 'prefleet_request_seconds_bucket{job="prefleet-gateway",service="gateway",op="POST /sessions/{session_id}/answers",le="+Inf"}'
        values: "0+10x10 100+10x20"
      - series: 'prefleet_request_seconds_bucket{job="prefleet-gateway",service="gateway",op="GET /sessions",le="0.5"}'
        values: "0+0x30"
      - series: 'prefleet_request_seconds_bucket{job="prefleet-gateway",service="gateway",op="GET /sessions",le="+Inf"}'
        values: "0+50x30"
    alert_rule_test:
      - eval_time: 10m
        alertname: PrefleetSlowAnswers
        exp_alerts: []
      - eval_time: 30m
        alertname: PrefleetSlowAnswers
        exp_alerts:
          - exp_labels: {severity: warning, job: prefleet-gateway}
            exp_annotations:
              summary: "operators wait more than 1 s for the next query (p95 over 10 min)"
              description: >-
                The p95 of an answer, HTTP in to next query out, is above 1 s. Add planner workers or
                check the queue depths.

  # Queues and re-sent chunks.
  - interval: 1m
    input_series:
      - series: 'prefleet_queue_depth{job="prefleet-learner",instance="h:9104",service="learner"}'
        values: "0 12 12 12 12 12 12 12"
      - series: 'prefleet_queue_depth{job="prefleet-spec-store",instance="h:9101",service="spec_store"}'
        values: "0 12 0 12 0 12 0 12"
      - series: 'prefleet_pool_resent_total{job="prefleet-learner",instance="h:9104"}'
        values: "0 4 8 8 8 8 20 20"
    alert_rule_test:
      - eval_time: 7m
        alertname: PrefleetQueueBacklog
        exp_alerts:
          - exp_labels: {severity: warning, job: prefleet-learner, instance: "h:9104", service: learner}
            exp_annotations:
              summary: "learner at h:9104 has had over 8 requests waiting for 5 min"
              description: >-
                Every worker thread is busy (`--threads`); requests wait and may time out.
      - eval_time: 3m
        alertname: PrefleetPlannerWorkersFailing
        exp_alerts: []
      - eval_time: 7m
        alertname: PrefleetPlannerWorkersFailing
        exp_alerts:
          - exp_labels: {severity: warning, job: prefleet-learner, instance: "h:9104"}
            exp_annotations:
              summary: "more than 10 planning chunks were re-sent in 15 min"
              description: >-
                Planner workers disappear mid-request (crashes, restarts, lost links); the work is done
                by the others, but slower. See the planner workers' logs.
