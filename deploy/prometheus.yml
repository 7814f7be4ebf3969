# Scraping the fleet `prefleet up` starts with its default ports (one machine). On several hosts
# give each service `--metrics-host` and list its address here.
global:
  scrape_interval: 15s
  evaluation_interval: 15s

rule_files:
  - prometheus-alerts.yml

scrape_configs:
  - job_name: prefleet-spec-store
    static_configs:
      - targets: ["127.0.0.1:9101"]
  - job_name: prefleet-planner
    static_configs:
      - targets: ["127.0.0.1:9102", "127.0.0.1:9103"]
  - job_name: prefleet-learner
    static_configs:
      - targets: ["127.0.0.1:9104"]
  - job_name: prefleet-gateway
    static_configs:
      - targets: ["127.0.0.1:8080"]
