# A Prometheus scrape job for evo's pods (docs/deploy.md): every pod of the evo
# namespace annotated prometheus.io/scrape: "true", at its prometheus.io/port.
# Add it under scrape_configs of the Prometheus server's configuration.
scrape_configs:
  - job_name: evo
    kubernetes_sd_configs:
      - role: pod
        namespaces:
          names: [evo]
    relabel_configs:
      - source_labels: [__meta_kubernetes_pod_annotation_prometheus_io_scrape]
        action: keep
        regex: "true"
      - source_labels: [__address__, __meta_kubernetes_pod_annotation_prometheus_io_port]
        action: replace
        regex: '([^:]+)(?::\d+)?;(\d+)'
        replacement: '$1:$2'
        target_label: __address__
      - source_labels: [__meta_kubernetes_pod_label_app]
        target_label: app
      - source_labels: [__meta_kubernetes_pod_name]
        target_label: pod
