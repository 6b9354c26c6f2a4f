# metrics.csv in the run dir alone (written whatever the backend), no second CSV format
backend: csv
